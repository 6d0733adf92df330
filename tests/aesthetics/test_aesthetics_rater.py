"""Tests of the simulated rater (autophoto.aesthetics.rater): terms in range on any view,
crops and degenerate views, determinism, hand-picked pose pairs found from scene geometry
(bare wall vs sofa, exposure, truncation), the panel (votes, preferences, crop scores) and
the pixel-statistics baseline."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from autophoto.aesthetics.rater import (
    TERM_NAMES,
    TERMS,
    Panel,
    PixelBaseline,
    Rater,
    RaterWeights,
    analyse,
    calibration_report,
    crop_view,
    pair_accuracy,
    pixel_statistics,
    small_margin_pairs,
    spearman,
)
from autophoto.world.navigation import Pose
from autophoto.world.render import View, apply_exposure

KEY = ("apartments", 3)
KEY2 = ("apartments", 1002)
SIZE = 96


def _random_views(world_navigator, world_renderer, key=KEY, n=24, size=(SIZE, SIZE), seed=0):
    nav = world_navigator(*key)
    r = world_renderer(*key, *size)
    rng = np.random.default_rng(seed)
    return [r.render(nav.sample_pose(rng)) for _ in range(n)]


def _check_terms(view):
    rater = Rater()
    t = rater.terms(view)
    assert set(TERM_NAMES) <= set(t)
    for name in TERM_NAMES:
        assert math.isfinite(t[name]) and 0.0 <= t[name] <= 1.0, (name, t[name])
    s = rater.score(view)
    assert math.isfinite(s) and 1.0 <= s <= 10.0
    return t, s


def _object_cut(view, oid, band=3):
    m = view.object_id == oid
    b = m[:, :band].sum() + m[:, -band:].sum() + m[:band].sum()
    return b / band / math.sqrt(max(int(m.sum()), 1))


def _facing_views(scene, nav, renderer, category, dmin=1.8, dmax=3.2, step=0.25):
    """Views from navigable spots 1.8-3.2 m from each object of ``category`` in its room,
    looking at the object's centre: [(object pixel share, object, pose, view)]."""
    out = []
    for o in scene.objects:
        if o.category != category:
            continue
        cx, cy = (o.aabb[0] + o.aabb[3]) / 2, (o.aabb[1] + o.aabb[4]) / 2
        for x in np.arange(cx - dmax, cx + dmax + 1e-9, step):
            for y in np.arange(cy - dmax, cy + dmax + 1e-9, step):
                if not dmin <= math.hypot(x - cx, y - cy) <= dmax or not nav.is_navigable(x, y):
                    continue
                if nav.room_at(x, y) != o.room:
                    continue
                p = Pose(x, y, math.degrees(math.atan2(cy - y, cx - x)))
                v = renderer.render(p)
                share = float((v.object_id == o.id).mean())
                if share > 0:
                    out.append((share, o, p, v))
    return out


@pytest.fixture(scope="module", params=[KEY, KEY2], ids=["apartments-3", "apartments-1002"])
def sofa_shot(request, world_scene, world_navigator, world_renderer):
    """The best-framed view of a sofa (whole, not cut, nothing near the lens)."""
    key = request.param
    scene, nav, r = world_scene(*key), world_navigator(*key), world_renderer(*key, SIZE, SIZE)
    rater = Rater()
    cands = [c for c in _facing_views(scene, nav, r, "sofa")
             if _object_cut(c[3], c[1].id) < 0.1 and rater.terms(c[3])["near_share"] < 0.02]
    assert cands, f"no clear view of a sofa in {scene.name}"
    share, obj, pose, view = max(cands, key=lambda c: c[0])
    assert share > 0.08
    return key, obj, pose, view


# ------------------------------------------------------------------------------ ranges
@pytest.mark.slow
def test_terms_in_range_on_random_views_and_sizes(world_navigator, world_renderer):
    for size in ((SIZE, SIZE), (64, 48)):
        for v in _random_views(world_navigator, world_renderer, n=16, size=size):
            _check_terms(v)


def test_degenerate_views():
    h, w = 40, 56
    none = np.full((h, w), -1, np.int32)
    black = View(np.zeros((h, w, 3), np.uint8), np.ones((h, w), np.float32), none, none)
    t, s = _check_terms(black)
    assert t["exposure"] == 0.0 and t["subject_area"] == 0.0
    blank = View(np.full((h, w, 3), 128, np.uint8), np.full((h, w), np.inf, np.float32), none, none)
    t, s = _check_terms(blank)
    assert t["clearance"] == 1.0 and t["rule_of_thirds"] == 0.0 and t["clutter"] < 0.05
    nan = View(np.full((h, w, 3), 255, np.uint8), np.full((h, w), np.nan, np.float32), none, none)
    t, _ = _check_terms(nan)
    assert t["exposure"] == 0.0  # fully clipped white
    zero_depth = View(black.rgb, np.zeros((h, w), np.float32), np.zeros((h, w), np.int32),
                      np.zeros((h, w), np.int32))
    _check_terms(zero_depth)


def test_tiny_crops(world_navigator, world_renderer):
    v = _random_views(world_navigator, world_renderer, n=3)
    for view in v:
        for box in ((0, 0, 1, 1), (10, 20, 12, 23), (0, 5, SIZE, 6), (5, 0, 6, SIZE), (0, 0, SIZE, SIZE)):
            c = crop_view(view, box)
            assert c.rgb.shape[:2] == (box[3] - box[1], box[2] - box[0]) == c.depth.shape == c.object_id.shape
            _check_terms(c)


def test_crop_view_bounds_and_contents(world_navigator, world_renderer):
    v = _random_views(world_navigator, world_renderer, n=1)[0]
    c = crop_view(v, (3, 4, 50, 60))
    assert np.array_equal(c.rgb, v.rgb[4:60, 3:50]) and np.array_equal(c.category_id, v.category_id[4:60, 3:50])
    assert c.pose == v.pose
    for bad in ((0, 0, 0, 5), (-1, 0, 5, 5), (0, 0, SIZE + 1, 5), (10, 10, 5, 20), "abc"):
        with pytest.raises(ValueError, match="crop box"):
            crop_view(v, bad)


def test_needs_depth_and_segmentation(world_navigator, world_renderer):
    nav, r = world_navigator(*KEY), world_renderer(*KEY, SIZE, SIZE)
    v = r.render(nav.sample_pose(np.random.default_rng(1)), depth=False)
    with pytest.raises(ValueError, match="depth"):
        Rater().score(v)


# ------------------------------------------------------------------------------ determinism, hash
def test_deterministic(world_navigator, world_renderer):
    nav, r = world_navigator(*KEY), world_renderer(*KEY, SIZE, SIZE)
    p = nav.sample_pose(np.random.default_rng(7))
    a, b = r.render(p), r.render(p)
    assert Rater().terms(a) == Rater().terms(b)
    assert Rater().score(a) == Rater().score(b)
    for name, fn in TERMS.items():  # the standalone term functions agree with terms()
        assert fn(a) == pytest.approx(Rater().terms(a)[name], abs=1e-12)


def test_hash():
    h = Rater().hash
    assert h == Rater(RaterWeights()).hash and len(h) == 12 and int(h, 16) >= 0
    assert Rater(replace(RaterWeights(), truncation=2.0)).hash != h
    assert Rater(replace(RaterWeights(), offset=0.3)).hash != h
    with pytest.raises(ValueError):
        RaterWeights(truncation=-1.0)
    with pytest.raises(ValueError):
        RaterWeights(near_penalty=1.5)


# ------------------------------------------------------------------------------ pose pairs
@pytest.mark.slow
def test_bare_wall_close_up_below_sofa_view(sofa_shot, world_scene, world_renderer, wall_spots):
    key, obj, pose, view = sofa_shot
    spots = wall_spots(world_scene(*key), 0.45)
    assert spots
    r = world_renderer(*key, SIZE, SIZE)
    rater = Rater()
    sofa = rater.score(view)
    for wall_pose, *_ in spots[:: max(1, len(spots) // 5)]:
        wall = r.render(wall_pose)
        t = rater.terms(wall)
        assert t["clearance"] < 0.2 and t["subject_area"] < 0.05 and t["depth_layering"] < 0.2
        assert rater.score(wall) < sofa - 2.0


def test_exposure_pairs(sofa_shot, world_renderer):
    key, obj, pose, view = sofa_shot
    r = world_renderer(*key, SIZE, SIZE)
    rater = Rater()
    s1, e1 = rater.score(view), rater.terms(view)["exposure"]
    assert e1 > 0.8
    for gain in (0.3, 0.5, 4.0):
        v = r.render(pose, exposure=gain)
        assert rater.terms(v)["exposure"] < e1 - 0.4, gain
        assert rater.score(v) < s1 - 1.5, gain


def test_exposure_penalised_on_random_views(world_navigator, world_renderer):
    rater = Rater()
    views = _random_views(world_navigator, world_renderer, KEY2, n=30, seed=3)
    checked = 0
    for v in views:
        s1 = rater.score(v)
        if s1 < 5.0:  # a poor view has little to lose
            continue
        checked += 1
        for gain in (4.0, 0.5):
            w = View(apply_exposure(v.rgb, gain), v.depth, v.object_id, v.category_id)
            assert rater.score(w) < s1 - 0.8, (gain, s1)
    assert checked >= 10, f"only {checked} of {len(views)} views scored >= 5"


def test_truncated_sofa_below_framed_sofa(sofa_shot, world_renderer):
    key, obj, pose, view = sofa_shot
    r = world_renderer(*key, SIZE, SIZE)
    rater = Rater()
    framed = rater.terms(view)
    assert framed["truncation"] > 0.4  # other things at the frame's edge count too
    n_cut = 0
    for turn in (-40, 40):
        v = r.render(Pose(pose.x, pose.y, pose.yaw_deg + turn))
        if not ((v.object_id == obj.id).mean() > 0.05 and _object_cut(v, obj.id) > 0.5):
            continue  # the sofa left the frame or is not at the edge
        n_cut += 1
        assert rater.terms(v)["truncation"] < framed["truncation"] - 0.2
        assert rater.score(v) < rater.score(view)
    assert n_cut >= 1


def test_min_crop_changes_score_little(world_navigator, world_renderer):
    rater = Rater()
    rng = np.random.default_rng(0)
    d = []
    for v in _random_views(world_navigator, world_renderer, n=20, seed=5):
        a = rng.integers(1, 6, 4)
        d.append(abs(rater.score(crop_view(v, (a[0], a[1], SIZE - a[2], SIZE - a[3]))) - rater.score(v)))
    assert np.mean(d) < 0.25


# ------------------------------------------------------------------------------ panel
@pytest.fixture(scope="module")
def panel():
    return Panel(n_raters=40, seed=1)


def test_panel_raters_deterministic(panel):
    again = Panel(n_raters=40, seed=1)
    assert [r.hash for r in again.raters] == [r.hash for r in panel.raters] and again.hash == panel.hash
    assert np.array_equal(again.bias, panel.bias)
    other = Panel(n_raters=40, seed=2)
    assert other.hash != panel.hash and [r.hash for r in other.raters] != [r.hash for r in panel.raters]
    with pytest.raises(ValueError):
        Panel(n_raters=0)


def test_panel_vectorised_scores_match_raters(panel, world_navigator, world_renderer):
    for v in _random_views(world_navigator, world_renderer, n=4, seed=9):
        t = Rater().terms(v)
        np.testing.assert_allclose(panel.rater_scores(t), [r.score_from_terms(t) for r in panel.raters], atol=1e-9)
        assert panel.rater_scores(v).shape == (len(panel),)


def test_votes_track_noiseless_score(panel, world_navigator, world_renderer):
    rng = np.random.default_rng(0)
    views = _random_views(world_navigator, world_renderer, n=30, seed=11)
    means, scores = [], []
    for v in views:
        c = panel.votes(v, 200, rng)
        assert c.shape == (10,) and c.dtype.kind == "i" and c.sum() == 200 and (c >= 0).all()
        means.append((np.arange(1, 11) * c).sum() / c.sum())
        scores.append(panel.base_rater.score(v))
    assert np.corrcoef(means, scores)[0, 1] > 0.85
    assert abs(np.mean(means) - np.mean(scores)) < 0.6
    with pytest.raises(ValueError):
        panel.votes(views[0], 0, rng)


@pytest.mark.slow
def test_compare_symmetric_and_agrees_for_big_gaps(panel, world_navigator, world_renderer):
    rater = Rater()
    views = _random_views(world_navigator, world_renderer, n=30, seed=13)
    s = np.array([rater.score(v) for v in views])
    hi, lo = views[int(np.argmax(s))], views[int(np.argmin(s))]
    assert s.max() - s.min() > 1.5
    rng = np.random.default_rng(0)
    ab = [panel.compare(hi, lo, rng) for _ in range(300)]
    ba = [panel.compare(lo, hi, rng) for _ in range(300)]
    assert ab.count("a") / 300 > 0.9 and ba.count("b") / 300 > 0.9
    assert abs(ab.count("a") - ba.count("b")) < 30
    same = [panel.compare(hi, hi, rng) for _ in range(600)]
    assert abs(same.count("a") - same.count("b")) < 70 and same.count("tie") > 100
    assert set(same) <= {"a", "b", "tie"}
    assert panel.compare(hi, lo, rng, rater=3) in ("a", "b", "tie")
    with pytest.raises(ValueError):
        panel.compare(hi, lo, rng, rater=len(panel))


def test_crop_scores(panel, world_navigator, world_renderer):
    v = _random_views(world_navigator, world_renderer, n=1, seed=17)[0]
    boxes = [(0, 0, SIZE, SIZE), (10, 10, 80, 70), (0, 0, 20, 20), (40, 30, 96, 96)]
    rng = np.random.default_rng(0)
    s = panel.crop_scores(v, boxes, 6, rng)
    assert s.shape == (6, 4) and s.dtype.kind == "i" and s.min() >= 1 and s.max() <= 5
    assert panel.crop_scores(v, boxes, 100, rng).shape == (100, 4)  # more annotators than raters


# ------------------------------------------------------------------------------ pixel baseline, metrics
@pytest.mark.slow
def test_pixel_statistics_and_baseline():
    rng = np.random.default_rng(0)
    imgs = [rng.integers(0, 256, (24, 32, 3), dtype=np.uint8) for _ in range(3)]
    for im in imgs + [np.zeros((1, 1, 3), np.uint8)]:
        f = pixel_statistics(im)
        assert f.shape == (15,) and np.isfinite(f).all()
    x = rng.normal(size=(200, 4))
    y = 1 + x[:, 0] - 0.5 * x[:, 1] ** 2 + 0.3 * x[:, 2] * x[:, 3]
    pb = PixelBaseline().fit(x[:150], y[:150])
    assert spearman(pb.predict(x[150:]), y[150:]) > 0.95
    with pytest.raises(ValueError):
        pixel_statistics(np.zeros((4, 4), np.uint8))


def test_pairs_and_accuracy():
    s = np.array([1.0, 1.5, 2.4, 1.2, 5.0])
    g = np.array([0, 0, 0, 1, 1])
    p = small_margin_pairs(s, g, 0.3, 1.0)
    assert {tuple(x) for x in p} == {(0, 1), (1, 2)}
    assert pair_accuracy(s, s, p) == 1.0 and pair_accuracy(-s, s, p) == 0.0
    assert pair_accuracy(np.zeros(5), s, p) == 0.5


@pytest.mark.slow
def test_calibration_report_small():
    rep = calibration_report([KEY, KEY2], n_views=40, size=64, seed=0)
    assert rep["n_views"] == 40 and set(rep["per_scene"]) == {"apartments/3", "apartments/1002"}
    assert 1 <= rep["scores"]["min"] <= rep["scores"]["mean"] <= rep["scores"]["max"] <= 10
    assert 0 <= rep["bare_wall_share"] <= 1 and set(rep["terms"]) == set(TERM_NAMES)
    assert "spearman_furnished" in rep["pixel_baseline"] and len(rep["records"]) == 40


def test_analysis_is_resolution_independent(world_navigator, world_renderer):
    """The same pose at two resolutions gives close terms (shares and normalised coordinates)."""
    nav = world_navigator(*KEY)
    lo, hi = world_renderer(*KEY, 64, 64), world_renderer(*KEY, 128, 128)
    rng = np.random.default_rng(21)
    diffs = []
    for _ in range(10):
        p = nav.sample_pose(rng)
        a, b = Rater().score(lo.render(p)), Rater().score(hi.render(p))
        diffs.append(abs(a - b))
    assert np.mean(diffs) < 0.25
    assert analyse(lo.render(p)).h == 64
