"""The rater's terms pinned on tiny hand-built views (autophoto.aesthetics.rater.terms).

Every expected value below is worked out by hand from the layout (pixel counts, centroids,
border lines, depths, colours) and the formula in the term's docstring; the numbers written
as literals were computed on paper (and are checked against the formula written out again
here, never against another path of the package). Frames of 30 x 30 px have a border band
of max(1, round(0.03 * 30)) = 1 line, so only the outermost line counts as "on the border";
the 100 x 100 frame of the band test has a band of 3 lines weighted (3, 2, 1) / 6.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autophoto.aesthetics.rater import (
    TERM_NAMES,
    TERMS,
    Rater,
    RaterWeights,
    analyse,
    clearance,
    clutter,
    colourfulness,
    compute_terms,
    depth_layering,
    exposure,
    main_subject,
    near_share,
    openness,
    rule_of_thirds,
    smoothstep,
    subject_area,
    truncation,
    visual_balance,
)
from autophoto.world.geometry import CATEGORY_ID
from autophoto.world.render import View

PLANT, SOFA, RUG, WINDOW, WALL, FLOOR = (CATEGORY_ID[c] for c in ("plant", "sofa", "rug", "window", "wall", "floor"))
# interest: plant 1.0, sofa 0.9, rug 0.1, window 0.25 (CATEGORY_INTEREST); subjects: plant, sofa, rug


def ss(e0, e1, x):
    """smoothstep written out again (3t^2 - 2t^3 on the clipped ramp)."""
    t = min(1.0, max(0.0, (x - e0) / (e1 - e0)))
    return 3 * t * t - 2 * t * t * t


class Layout:
    """A hand-built view: grey RGB, 2 m depth, nothing hit (-1) until objects are painted."""

    def __init__(self, h=30, w=30, grey=128, depth=2.0):
        self.rgb = np.full((h, w, 3), grey, np.uint8)
        self.depth = np.full((h, w), depth, np.float32)
        self.oid = np.full((h, w), -1, np.int32)
        self.cat = np.full((h, w), -1, np.int32)

    def paint(self, oid, cat, rows, cols, depth=None):
        """Object ``oid`` of category ``cat`` on rows r0..r1 and columns c0..c1 (inclusive)."""
        (r0, r1), (c0, c1) = rows, cols
        self.oid[r0:r1 + 1, c0:c1 + 1] = oid
        self.cat[r0:r1 + 1, c0:c1 + 1] = cat
        if depth is not None:
            self.depth[r0:r1 + 1, c0:c1 + 1] = depth
        return self

    def view(self):
        return View(self.rgb, self.depth, self.oid, self.cat)


def _only(an, n):
    """The index of the analysed object with ``n`` pixels (objects are reported by id order)."""
    (k,) = np.flatnonzero(an.n == n)
    return int(k)


# ------------------------------------------------------------------------------ analyse
def test_smoothstep_by_hand():
    assert smoothstep(0.0, 1.0, 0.5) == 0.5
    assert smoothstep(0.0, 1.0, 0.25) == pytest.approx(0.15625, abs=1e-12)  # 3/16 - 2/64
    assert smoothstep(0.2, 0.6, 0.1) == 0.0 and smoothstep(0.2, 0.6, 0.7) == 1.0
    np.testing.assert_allclose(smoothstep(0.0, 2.0, np.array([0.0, 1.0, 2.0])), [0.0, 0.5, 1.0])


def test_analyse_pixel_counts_centroids_and_edge_cuts_by_hand():
    lay = Layout()
    lay.paint(0, PLANT, (7, 12), (7, 12))  # 6 x 6, centred on row/col 9.5 -> (9.5 + 0.5) / 30 = 1/3
    lay.paint(2, SOFA, (14, 17), (0, 8))  # 4 x 9 on the left edge: 4 px on the border line
    lay.paint(3, SOFA, (26, 29), (20, 28))  # 4 x 9 on the bottom edge: 9 px, weighted 0.5
    lay.paint(5, SOFA, (2, 5), (21, 29))  # 4 x 9 on the right edge: 4 px
    lay.paint(7, RUG, (0, 1), (14, 17))  # 2 x 4 on the top edge: 4 px
    an = analyse(lay.view())
    assert (an.h, an.w) == (30, 30)
    # id 1, 4, 6 absent: only the five painted objects, in id order
    np.testing.assert_array_equal(an.n, [36, 36, 36, 36, 8])
    np.testing.assert_allclose(an.share, np.array([36, 36, 36, 36, 8]) / 900)
    np.testing.assert_allclose(an.cu, [1 / 3, 4.5 / 30, 24.5 / 30, 25.5 / 30, 16 / 30], atol=1e-12)
    np.testing.assert_allclose(an.cv, [1 / 3, 16 / 30, 28 / 30, 4 / 30, 1 / 30], atol=1e-12)
    # cut = border px (bottom x 0.5) / sqrt(n): 0; 4/6; 4.5/6; 4/6; 4/sqrt(8) = 1.41 -> clipped to 1
    np.testing.assert_allclose(an.cut, [0.0, 4 / 6, 4.5 / 6, 4 / 6, 1.0], atol=1e-12)
    np.testing.assert_allclose(an.interest, [1.0, 0.9, 0.9, 0.9, 0.1])
    np.testing.assert_array_equal(an.is_subject, [True] * 5)
    np.testing.assert_allclose(an.mass, np.array([1.0, 0.9, 0.9, 0.9, 0.1]) * an.share)
    assert an.subject_share == pytest.approx((4 * 36 + 8) / 900, abs=1e-12)


def test_border_band_weights_three_lines_3_2_1_on_a_100px_frame():
    """band = round(0.03 * 100) = 3 lines weighted (3, 2, 1) / 6: an object whose nearest column
    is 1 px from the edge is on lines 2 and 3 (weights 2/6 and 1/6), one 2 px away on line 3 only,
    one 3 px away on none."""
    lay = Layout(100, 100)
    lay.paint(0, SOFA, (10, 19), (1, 30))  # 10 rows on columns 1 and 2: 10 * (2 + 1) / 6 = 5 px
    lay.paint(1, SOFA, (40, 49), (2, 30))  # 10 rows on column 2: 10 * 1 / 6
    lay.paint(2, SOFA, (70, 79), (3, 30))  # 10 rows, none in the band
    lay.paint(3, SOFA, (40, 49), (60, 99))  # right edge, columns 99, 98, 97: 10 * (3 + 2 + 1) / 6 = 10 px
    lay.paint(4, SOFA, (97, 99), (60, 69))  # bottom, rows 99, 98, 97, x 0.5: 0.5 * 10 * 6 / 6 = 5 px
    an = analyse(lay.view())
    want = np.array([5 / math.sqrt(300), (10 / 6) / math.sqrt(290), 0.0, 10 / math.sqrt(400), 5 / math.sqrt(30)])
    np.testing.assert_allclose(an.cut, want, atol=1e-12)


def test_depth_histogram_near_share_and_q90_by_hand():
    lay = Layout(10, 10)
    lay.paint(0, SOFA, (0, 4), (0, 9), depth=1.0)  # 50 px in the 1 m bin
    lay.paint(1, WALL, (5, 9), (0, 9), depth=6.0)  # 50 px in the 6 m bin
    an = analyse(lay.view())
    np.testing.assert_allclose(an.depth_hist, [0.5, 0.0, 0.0, 0.5], atol=1e-12)
    # floor pixels take no part in the layering; pixels that hit nothing are far (20 m: the 6 m bin)
    lay = Layout(10, 10, depth=0.1)  # nothing hit: the 0.1 m is ignored
    lay.paint(0, FLOOR, (0, 4), (0, 9), depth=1.0)
    lay.paint(1, SOFA, (5, 9), (0, 4), depth=math.sqrt(2.0))  # log-midpoint of 1 and 2 m: half in each bin
    an = analyse(lay.view())
    np.testing.assert_allclose(an.depth_hist, np.array([12.5, 12.5, 0.0, 25.0]) / 50, atol=1e-12)
    assert an.near_share == 0.0  # the floor at 1 m is not near, the unhit 0.1 m is far
    assert an.depth_q90 == pytest.approx(20.0)


# ------------------------------------------------------------------------------ placement terms
def test_rule_of_thirds_and_balance_of_one_object_on_a_third_intersection():
    v = Layout().paint(0, PLANT, (7, 12), (7, 12)).view()  # centroid (1/3, 1/3), mass 1.0 * 36/900 = 0.04
    assert rule_of_thirds(v) == pytest.approx(1.0, abs=1e-12)  # D = 0, conf = smoothstep(0, 0.04, 0.04) = 1
    # balance: (dx, dy) = (-1/6, -1/6): exp(-(1/36 + 0.25/36) / (2 * 0.12^2)) = exp(-1.2056) = 0.29950
    assert visual_balance(v) == pytest.approx(math.exp(-(1.25 / 36) / (2 * 0.12**2)), abs=1e-12)
    assert visual_balance(v) == pytest.approx(0.29950, abs=1e-5)


def test_rule_of_thirds_and_balance_of_one_centred_object():
    v = Layout().paint(0, PLANT, (12, 17), (12, 17)).view()  # centroid (0.5, 0.5)
    # the nearest intersection is 1/6 away on both axes: exp(-(2/36) / (2 * 0.14^2)) = exp(-1.41723) = 0.242384
    assert rule_of_thirds(v) == pytest.approx(math.exp(-(2 / 36) / (2 * 0.14**2)), abs=1e-12)
    assert rule_of_thirds(v) == pytest.approx(0.242384, abs=1e-6)
    assert visual_balance(v) == pytest.approx(1.0, abs=1e-12)


def test_vertical_offsets_weigh_a_quarter_in_the_balance():
    # centroid (0.5, 1/3): dy = -1/6 only -> exp(-0.25/36 / 0.0288) = 0.78587; the same offset in x: 0.38093
    vert = Layout().paint(0, PLANT, (7, 12), (12, 17)).view()
    horiz = Layout().paint(0, PLANT, (12, 17), (7, 12)).view()
    assert visual_balance(vert) == pytest.approx(math.exp(-(0.25 / 36) / 0.0288), abs=1e-12)
    assert visual_balance(horiz) == pytest.approx(math.exp(-(1 / 36) / 0.0288), abs=1e-12)


def test_placement_terms_weigh_objects_by_interest_times_share():
    """A plant on the third intersection (mass 36/900 = 0.04) and a 4 x 4 rug centred (mass
    0.1 * 16/900): the mass-weighted mean, not the plain mean of the two objects."""
    lay = Layout()
    lay.paint(0, PLANT, (7, 12), (7, 12))
    lay.paint(1, RUG, (13, 16), (13, 16))  # rows 13..16: (14.5 + 0.5) / 30 = 0.5
    v = lay.view()
    mp, mr = 0.04, 0.1 * 16 / 900
    g_rug = math.exp(-(2 / 36) / (2 * 0.14**2))
    assert rule_of_thirds(v) == pytest.approx((mp * 1.0 + mr * g_rug) / (mp + mr), abs=1e-12)
    cx = (mp * (1 / 3) + mr * 0.5) / (mp + mr) - 0.5  # the centre of mass, the same in x and y
    assert visual_balance(v) == pytest.approx(math.exp(-(cx**2 + 0.25 * cx**2) / (2 * 0.12**2)), abs=1e-12)


def test_placement_terms_fade_out_with_little_salient_mass():
    # 3 x 3 plant on the third intersection: mass 9/900 = 0.01 -> conf = smoothstep(0, 0.04, 0.01) = 0.15625
    v = Layout().paint(0, PLANT, (9, 11), (9, 11)).view()  # rows 9..11: centroid (10.5 / 30) = 0.35
    d = 0.35 - 1 / 3
    assert rule_of_thirds(v) == pytest.approx(0.15625 * math.exp(-(2 * d * d) / (2 * 0.14**2)), abs=1e-12)
    # only structure (interest 0) in view: no mass at all
    wall = Layout().paint(0, WALL, (0, 29), (0, 29)).view()
    assert rule_of_thirds(wall) == 0.0 and visual_balance(wall) == 0.0 and main_subject(wall) == 0.0


# ------------------------------------------------------------------------------ truncation, main subject
def test_truncation_of_a_sofa_cut_by_the_left_edge():
    v = Layout().paint(0, SOFA, (14, 17), (0, 8)).view()  # 36 px, 4 on the border: cut 4/6; M = 0.9 * 0.04
    m, cut = 0.036, 4 / 6
    conf = 0.972  # smoothstep(0, 0.04, 0.036): t = 0.9 -> 0.81 * 1.2
    p = m * cut / (m + 0.01)
    assert truncation(v) == pytest.approx(conf * (1 - p) + (1 - conf) * 0.5, abs=1e-12)
    assert truncation(v) == pytest.approx(0.478870, abs=1e-6)


def test_truncation_counts_subjects_only_and_the_bottom_edge_half():
    uncut = Layout().paint(0, SOFA, (10, 13), (10, 18)).view()
    assert truncation(uncut) == pytest.approx(0.972 * 1 + 0.028 * 0.5, abs=1e-12)  # P = 0
    # a window (not a subject) cut hard by the edge changes nothing
    lay = Layout().paint(0, SOFA, (10, 13), (10, 18)).paint(1, WINDOW, (0, 5), (0, 29))
    assert truncation(lay.view()) == pytest.approx(truncation(uncut), abs=1e-12)
    # the same sofa on the bottom edge: 9 border px x 0.5 -> cut 0.75 (on the right edge it would be 4/6)
    bottom = Layout().paint(0, SOFA, (26, 29), (10, 18)).view()
    p = 0.036 * 0.75 / 0.046
    assert truncation(bottom) == pytest.approx(0.972 * (1 - p) + 0.028 * 0.5, abs=1e-12)
    # nothing salient: the neutral 0.5
    assert truncation(Layout().view()) == 0.5


def test_main_subject_by_hand():
    # one uncut plant, M = 0.04: smoothstep(0.01, 0.08, 0.04) = 0.393586 (t = 3/7), dominant, whole
    one = Layout().paint(0, PLANT, (7, 12), (7, 12)).view()
    assert main_subject(one) == pytest.approx(ss(0.01, 0.08, 0.04), abs=1e-12)
    assert main_subject(one) == pytest.approx(0.393586, abs=1e-6)
    # a second, equal-mass plant: M_max / sum M = 1/2 -> x (0.4 + 0.3); argmax takes the first (id 0)
    two = Layout().paint(0, PLANT, (7, 12), (7, 12)).paint(1, PLANT, (7, 12), (17, 22)).view()
    assert main_subject(two) == pytest.approx(ss(0.01, 0.08, 0.04) * 0.7, abs=1e-12)
    # the main subject cut by the left edge (4 of 36 px on it: cut 4/6 -> x (1 - 0.6 * 4/6) = 0.6)
    cut = Layout().paint(0, PLANT, (14, 17), (0, 8)).view()
    assert main_subject(cut) == pytest.approx(ss(0.01, 0.08, 0.04) * 0.6, abs=1e-12)
    # the main subject is the largest MASS, not the largest object: an 8 x 8 rug (share 0.0711, mass
    # 0.00711) beside the plant (mass 0.04): dominance 0.04 / 0.04711, the plant's size and cut
    rug = Layout().paint(0, RUG, (18, 25), (18, 25)).paint(1, PLANT, (7, 12), (7, 12)).view()
    mr = 0.1 * 64 / 900
    assert main_subject(rug) == pytest.approx(ss(0.01, 0.08, 0.04) * (0.4 + 0.6 * 0.04 / (0.04 + mr)), abs=1e-12)


def test_main_subject_too_large_a_share():
    # 40 x 50 frame, a 25 x 44 sofa inside (share 1100/2000 = 0.55, M = 0.495): (1 - smoothstep(0.45, 0.85, 0.55))
    v = Layout(40, 50).paint(0, SOFA, (5, 29), (3, 46)).view()
    assert main_subject(v) == pytest.approx(1 - 0.15625, abs=1e-12)  # t = 0.25: 3/16 - 2/64 = 0.15625


# ------------------------------------------------------------------------------ counts, area
def test_clutter_soft_count_by_hand():
    # log-normal bump around N = 4: exp(-ln((N + 1) / 5)^2 / (2 * 0.5^2))
    def bump(n):
        return math.exp(-math.log((n + 1) / 5) ** 2 / 0.5)

    lay = Layout()
    for i, c0 in enumerate((1, 8, 15, 22)):  # four 4 x 4 plants: share 16/900 = 0.0178 >= 0.012, count 1 each
        lay.paint(i, PLANT, (1, 4), (c0, c0 + 3))
    assert clutter(lay.view()) == pytest.approx(1.0, abs=1e-12)
    one = Layout().paint(0, PLANT, (1, 4), (1, 4)).view()
    assert clutter(one) == pytest.approx(bump(1), abs=1e-12)
    assert clutter(one) == pytest.approx(0.186527, abs=1e-6)
    assert clutter(Layout().view()) == pytest.approx(bump(0), abs=1e-12)  # nothing: N = 0
    nine = Layout()
    for i in range(9):  # nine 4 x 4 plants on a 3 x 3 grid: N = 9 -> exp(-ln(2)^2 / 0.5) = 0.382546
        r0, c0 = 2 + 10 * (i // 3), 2 + 10 * (i % 3)
        nine.paint(i, PLANT, (r0, r0 + 3), (c0, c0 + 3))
    assert clutter(nine.view()) == pytest.approx(0.382546, abs=1e-6)
    # a 7 px subject (share 0.00778): smoothstep(0.002, 0.012, 7/900) = 0.5 of a subject
    lay = Layout(10, 90)  # 900 px
    lay.oid[0, :7], lay.cat[0, :7] = 0, PLANT
    n = ss(0.002, 0.012, 7 / 900)
    assert clutter(lay.view()) == pytest.approx(bump(n), abs=1e-12)
    # windows and walls are not subjects: they add nothing to the count
    lay = Layout().paint(0, PLANT, (1, 4), (1, 4)).paint(1, WINDOW, (10, 20), (10, 20)).paint(2, WALL, (25, 29), (0, 29))
    assert clutter(lay.view()) == pytest.approx(bump(1), abs=1e-12)


def test_subject_area_by_hand():
    def want(a):
        return (1 - math.exp(-a / 0.12)) * (1 - 0.8 * ss(0.6, 1.0, a))

    lay = Layout(10, 10)
    lay.cat[:3, :5] = SOFA  # 15 % of the pixels on a subject (the object ids do not matter here)
    assert subject_area(lay.view()) == pytest.approx(want(0.15), abs=1e-12)
    assert subject_area(lay.view()) == pytest.approx(0.713495, abs=1e-6)
    lay.cat[:8, :] = SOFA  # 80 %: the close-up penalty, smoothstep(0.6, 1, 0.8) = 0.5
    assert subject_area(lay.view()) == pytest.approx((1 - math.exp(-0.8 / 0.12)) * 0.6, abs=1e-12)
    lay.cat[:] = WINDOW  # structure only
    assert subject_area(lay.view()) == 0.0


# ------------------------------------------------------------------------------ depth terms
def test_depth_layering_entropy_by_hand():
    lay = Layout(4, 4)
    for row, d in enumerate((1.0, 2.0, 3.5, 6.0)):  # one quarter in each bin: entropy ln 4 / ln 4
        lay.paint(row, SOFA, (row, row), (0, 3), depth=d)
    assert depth_layering(lay.view()) == pytest.approx(1.0, abs=1e-12)
    two = Layout(4, 4).paint(0, SOFA, (0, 1), (0, 3), depth=1.0).paint(1, WALL, (2, 3), (0, 3), depth=6.0)
    assert depth_layering(two.view()) == pytest.approx(0.5, abs=1e-12)  # ln 2 / ln 4
    # 1/4 at 1 m, 3/4 at 2 m: -(0.25 ln 0.25 + 0.75 ln 0.75) / ln 4 = 0.405639
    lay = Layout(4, 4).paint(0, SOFA, (0, 0), (0, 3), depth=1.0).paint(1, WALL, (1, 3), (0, 3), depth=2.0)
    assert depth_layering(lay.view()) == pytest.approx(0.405639, abs=1e-6)
    one = Layout(4, 4).paint(0, WALL, (0, 3), (0, 3), depth=3.5).view()
    assert depth_layering(one) == 0.0  # a bare wall: one layer


def test_near_share_and_clearance_by_hand():
    lay = Layout(4, 4, depth=0.1)  # rows 2-3 hit nothing: far, whatever the depth says
    lay.paint(0, WALL, (0, 0), (0, 3), depth=0.5)  # weight 1 (<= 0.6 m)
    lay.paint(1, WALL, (1, 1), (0, 3), depth=0.9)  # weight (1.0 - 0.9) / 0.4 = 0.25
    v = lay.view()
    assert near_share(v) == pytest.approx(0.25 * 1 + 0.25 * 0.25, abs=1e-6)  # float32 0.9
    assert clearance(v) == pytest.approx(1 - 0.3125, abs=1e-6)
    half = Layout(4, 4).paint(0, WALL, (0, 3), (0, 3), depth=0.8).view()
    assert clearance(half) == pytest.approx(0.5, abs=1e-6)  # float32 0.8


def test_openness_reads_the_90th_depth_percentile():
    lay = Layout(10, 10).paint(0, WALL, (0, 9), (0, 9), depth=1.0)
    lay.paint(1, SOFA, (8, 9), (0, 9), depth=5.0)  # 80 px at 1 m, 20 at 5 m: q90 = 5 (median 1, mean 1.8)
    assert openness(lay.view()) == 1.0
    lay.paint(1, SOFA, (9, 9), (0, 9), depth=1.0)  # all 1 m
    assert openness(lay.view()) == 0.0
    mid = Layout(10, 10).paint(0, WALL, (0, 9), (0, 9), depth=3.15).view()  # halfway between 1.8 and 4.5
    assert openness(mid) == pytest.approx(0.5, abs=1e-5)


# ------------------------------------------------------------------------------ exposure, colour
def test_exposure_of_a_uniform_grey_by_hand():
    v = Layout(10, 10, grey=102).view()  # Y = 0.4 everywhere (the Rec. 709 weights sum to 1)
    # smoothstep(0.10, 0.38, 0.4) = 1; smoothstep(0.22, 0.55, 0.4): t = 0.18/0.33 -> 0.567993; no clipping
    assert exposure(v) == pytest.approx(ss(0.22, 0.55, 0.4), abs=1e-12)
    assert exposure(v) == pytest.approx(0.567993, abs=1e-6)
    dark = Layout(10, 10, grey=51).view()  # Y = 0.2: t = 0.1/0.28 and t = 0 for the highlights -> 0
    assert exposure(dark) == 0.0


def test_exposure_clipping_and_washed_out_by_hand():
    lay = Layout(10, 10, grey=128)
    lay.rgb[0] = 255  # 10 % of the pixels clipped white
    an = analyse(lay.view())
    assert an.lum_mean == pytest.approx((90 * 128 + 10 * 255) / 100 / 255, abs=1e-12)
    assert an.clip_hi == pytest.approx(0.1) and an.clip_lo == 0.0 and an.lum_q99 == pytest.approx(1.0)
    # mean Y 0.5518: under = 1, over = 1; clipping: 1 - smoothstep(0.03, 0.30, 0.1) = 0.833206
    assert exposure(lay.view()) == pytest.approx(1 - ss(0.03, 0.30, 0.1), abs=1e-12)
    assert exposure(lay.view()) == pytest.approx(0.833206, abs=1e-6)
    lay = Layout(10, 10, grey=128)
    lay.rgb[:3] = 8  # 30 % of the pixels black (every channel <= 8): 1 - smoothstep(0.10, 0.50, 0.3) = 0.5
    an = analyse(lay.view())
    assert an.clip_lo == pytest.approx(0.3)
    ymean = (70 * 128 + 30 * 8) / 100 / 255  # 0.3608: under = smoothstep(0.1, 0.38, .) * smoothstep(0.22, 0.55, q99)
    want = ss(0.10, 0.38, ymean) * ss(0.22, 0.55, 128 / 255) * 0.5
    assert exposure(lay.view()) == pytest.approx(want, abs=1e-12)
    lay = Layout(10, 10, grey=128)
    lay.rgb[0, :, 1] = 250  # a channel at exactly 250 counts as clipped (>= 250); 249 does not
    assert analyse(lay.view()).clip_hi == pytest.approx(0.1)
    lay.rgb[0, :, 1] = 249
    assert analyse(lay.view()).clip_hi == 0.0
    lay.rgb[0] = (9, 8, 8)  # one channel above 8: not black
    assert analyse(lay.view()).clip_lo == 0.0
    bright = Layout(10, 10, grey=214).view()  # Y = 0.8392: washed out, 1 - smoothstep(0.72, 0.95, .)
    assert exposure(bright) == pytest.approx(1 - ss(0.72, 0.95, 214 / 255), abs=1e-12)


def test_luminance_uses_the_rec709_weights():
    lay = Layout(3, 1)
    lay.rgb[0], lay.rgb[1], lay.rgb[2] = (200, 0, 0), (0, 200, 0), (0, 0, 200)
    an = analyse(lay.view())
    assert an.lum_mean == pytest.approx(200 / 255 * (0.2126 + 0.7152 + 0.0722) / 3, abs=1e-12)
    lay.rgb[:] = (0, 200, 0)
    assert analyse(lay.view()).lum_mean == pytest.approx(0.7152 * 200 / 255, abs=1e-12)
    lay.rgb[:] = (200, 0, 0)
    assert analyse(lay.view()).lum_mean == pytest.approx(0.2126 * 200 / 255, abs=1e-12)


def test_colourfulness_by_hand():
    flat = Layout(4, 4)
    flat.rgb[:] = (200, 100, 50)  # rg = 100, yb = 150 - 50 = 100, no spread: M = 0.3 * sqrt(2) * 100
    assert colourfulness(flat.view()) == pytest.approx(1 - math.exp(-0.3 * math.sqrt(2) * 100 / 30), abs=1e-12)
    assert colourfulness(flat.view()) == pytest.approx(0.756883, abs=1e-6)
    half = Layout(4, 4)
    half.rgb[:] = 0
    half.rgb[:2] = (60, 0, 0)  # rg: half 60 (sd 30, mean 30); yb: half 30 (sd 15, mean 15), population sd
    m = math.sqrt(30**2 + 15**2) + 0.3 * math.sqrt(30**2 + 15**2)
    assert colourfulness(half.view()) == pytest.approx(1 - math.exp(-m / 30), abs=1e-12)
    grey = Layout(4, 4).view()
    assert colourfulness(grey) == 0.0


# ------------------------------------------------------------------------------ the score
def test_score_from_hand_terms():
    base = {t: 0.0 for t in TERM_NAMES} | {"near_share": 0.0, "subject_share": 0.0}
    r = Rater()
    # every term 1: q = 0.35 + 0.45 = 0.8 -> 1 + 9 * 0.8
    assert r.score_from_terms(base | {t: 1.0 for t in TERM_NAMES}) == pytest.approx(8.2, abs=1e-12)
    # only rule of thirds (weight 1.5) and exposure (0.5) of the weights' sum 9.6
    t = base | {"rule_of_thirds": 1.0, "exposure": 1.0}
    assert r.score_from_terms(t) == pytest.approx(1 + 9 * (0.35 + 0.45 * 2.0 / 9.6), abs=1e-12)
    # only truncation (1.5) and exposure: the same; only colourfulness (0.3) and exposure: less
    assert r.score_from_terms(base | {"truncation": 1.0, "exposure": 1.0}) == pytest.approx(r.score_from_terms(t))
    assert r.score_from_terms(base | {"colourfulness": 1.0, "exposure": 1.0}) == pytest.approx(
        1 + 9 * (0.35 + 0.45 * 0.8 / 9.6), abs=1e-12)
    # the penalties: near_share 0.8 -> x (1 - 0.2), exposure 0.5 -> x (1 - 0.7 * 0.5)
    t = base | {"exposure": 0.5, "near_share": 0.8}
    q = 0.35 + 0.45 * 0.25 / 9.6
    assert r.score_from_terms(t) == pytest.approx(1 + 9 * q * 0.8 * 0.65, abs=1e-12)
    t = base | {"exposure": 1.0, "near_share": 0.525}  # halfway up the near ramp: x (1 - 0.2 * 0.5)
    assert r.score_from_terms(t) == pytest.approx(1 + 9 * (0.35 + 0.45 * 0.5 / 9.6) * 0.9, abs=1e-12)
    # clipped to the 1..10 scale
    hi = Rater(RaterWeights(offset=1.0, gain=1.0))
    assert hi.score_from_terms(base | {t: 1.0 for t in TERM_NAMES}) == 10.0


def test_score_of_a_hand_built_view_is_the_formula_of_its_terms():
    lay = Layout()
    lay.paint(0, PLANT, (7, 12), (7, 12), depth=1.0)
    lay.paint(1, SOFA, (20, 27), (2, 20), depth=2.0)
    lay.paint(2, WALL, (0, 5), (20, 29), depth=6.0)
    v = lay.view()
    t = compute_terms(v)
    w = RaterWeights().term_weights()
    q = 0.35 + 0.45 * sum(w[k] * t[k] for k in TERM_NAMES) / sum(w.values())
    factor = (1 - 0.2 * ss(0.25, 0.8, t["near_share"])) * (1 - 0.7 * (1 - t["exposure"]))
    assert Rater().score(v) == pytest.approx(1 + 9 * min(max(q * factor, 0), 1), abs=1e-12)
    for name, fn in TERMS.items():
        assert t[name] == fn(v), name


def test_every_term_is_symmetric_under_a_horizontal_flip():
    """Documented: flips are label preserving (the left and right edges weigh the same)."""
    lay = Layout()
    lay.paint(0, PLANT, (7, 12), (0, 5), depth=1.0)
    lay.paint(1, SOFA, (20, 29), (3, 20), depth=2.0)
    lay.paint(3, RUG, (1, 3), (24, 29), depth=3.0)
    lay.rgb[::3, ::2] = (200, 40, 10)
    v = lay.view()
    f = View(lay.rgb[:, ::-1].copy(), lay.depth[:, ::-1].copy(), lay.oid[:, ::-1].copy(), lay.cat[:, ::-1].copy())
    a, b = compute_terms(v), compute_terms(f)
    for k in a:
        assert a[k] == pytest.approx(b[k], abs=1e-12), k
    # not under a vertical flip: the bottom edge cuts count half
    g = View(lay.rgb[::-1].copy(), lay.depth[::-1].copy(), lay.oid[::-1].copy(), lay.cat[::-1].copy())
    assert compute_terms(g)["truncation"] != pytest.approx(a["truncation"], abs=1e-6)
