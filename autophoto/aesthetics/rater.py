"""A transparent simulated rater: the stand-in for the AVA and CPC human raters.

Human judgements are not available offline, so every "human" score in this project comes
from :class:`Rater`, a hand-written function of what a view shows. It reads the renderer's
privileged depth and segmentation maps (never available to the learned model, which must
imitate it from pixels) and rewards COMPOSITION, not only the presence of furniture:

======================  ===============================================================
term                    what it measures (formulas in each function's docstring)
======================  ===============================================================
``subject_area``        share of the frame on furniture/decor, preferring a middle range
``rule_of_thirds``      subjects' centroids near the third intersections (Liu et al. 2010)
``visual_balance``      centre of visual mass near the frame centre (Liu et al. 2010)
``truncation``          subjects not cut by the frame edge (big, salient objects count most)
``main_subject``        one clearly dominant subject of a useful size
``clutter``             a moderate number of distinct visible subjects (about 4)
``depth_layering``      foreground / middle / background layers (entropy of depth bins)
``clearance``           no wall or obstacle within ~0.8 m
``openness``            a deep view (through a doorway, along a room), 90th depth percentile
``exposure``            mean luminance in range, highlights used, few clipped pixels
``colourfulness``       Hasler and Suesstrunk (2003), soft-saturated
======================  ===============================================================

Every term is a float in [0, 1], computed from shares and normalised coordinates, so it
works at any resolution and on crops (:func:`crop_view`). The score is

    q      = offset + gain * sum_i(w_i t_i) / sum_i(w_i)
    factor = (1 - near_penalty * smoothstep(0.25, 0.8, near_share))
             * (1 - exposure_penalty * (1 - t_exposure))
    score  = 1 + 9 * clip(q * factor, 0, 1)                  (the AVA 1..10 scale)

The multiplicative factor is the "egregious fault" penalty: a wall close-up or a badly
exposed frame (gain x4 or x0.5) loses most of its score whatever else it shows.

:class:`Panel` turns the noiseless score into noisy judgements: raters whose weights are
drawn log-normally around the base weights, a per-rater bias and noise per judgement;
AVA-like vote histograms, pairwise preferences with ties, and CPC-like integer crop scores.

:func:`pixel_statistics` and :class:`PixelBaseline` are the control: a quadratic ridge
regression on global pixel statistics. :func:`calibration_report` measures how much of the
rater such a baseline explains (it should explain clearly less on views with furniture than
overall: most of the easy signal is "is there furniture in view").

Calibration (``calibration_report`` on apartments/train 0-9, 1500 random views at 128 px,
seed 0, rater hash cf87187a632b): scores 6.07 +- 0.93 (min 2.0, p5 4.0, p50 6.36, p95 7.04,
max 7.48), left-skewed (-1.6: a tail of wall and furniture close-ups); scene means
5.80-6.30, scene std 0.80-1.09 (mean 0.92; the paper's Gibson scenes: 0.6-0.9); 6.1 % of a
scene's views lie above its mean + std (the paper: ~13 % beat tau). 6.6 % of views are bare
walls (furniture share < 1 %, score 4.17); 58 % are furnished (share >= 0.15, 6.24 +- 0.82).
The pixel baseline (fit on 750 views, tested on the other 750): Spearman 0.74 overall, 0.63
on furnished views; 68.4 % pair accuracy on within-scene furnished pairs 0.3-1.0 apart
(73.0 % on all views). A small CNN (4 stride-2 stages, global average pool, MSE on the
score, horizontal flips) trained 5 min on 2 CPU threads on 3600 train views at 96 px reached,
on 800 views of apartments/test: Spearman 0.86 overall, 0.81 furnished, 87 % on those pairs
(the baseline fit on the same 3600 views: 0.75, 0.66, 74 %).

Every term is symmetric under a horizontal flip (flips are label-preserving augmentation);
vertical flips are not (bottom-edge cuts and vertical balance are weighted differently).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from ..world.geometry import CATEGORIES, CATEGORY_ID, SUBJECT_CATEGORIES
from ..world.render import View

RATER_VERSION = 1  # bump when a formula changes: it enters Rater.hash (cache keys)

# --- Category interest (visual saliency weight) -------------------------------------------
# Art, plants, lamps, sofas and beds are what a photographer frames; rugs barely count;
# the building itself (wall, floor, ceiling, door frames) counts 0. Windows are structure
# but a natural focal point: they carry a little saliency (rule of thirds, balance) but are
# not "subjects" (area, clutter, truncation).
CATEGORY_INTEREST = {
    "wall_art": 1.0, "plant": 1.0, "lamp": 0.9, "sofa": 0.9, "bed": 0.9, "decor": 0.8,
    "armchair": 0.8, "bookshelf": 0.6, "dining_table": 0.7, "coffee_table": 0.6, "desk": 0.6,
    "kitchen_island": 0.6, "tv": 0.5, "chair": 0.5, "nightstand": 0.5, "side_table": 0.5,
    "bench": 0.5, "sideboard": 0.5, "shelving": 0.5, "office_chair": 0.4, "stool": 0.4,
    "kitchen_counter": 0.4, "curtain": 0.4, "tv_cabinet": 0.4, "wardrobe": 0.3, "fridge": 0.3,
    "ceiling_light": 0.3, "window": 0.25, "rug": 0.1,
}
_INTEREST = np.array([0.0] + [CATEGORY_INTEREST.get(c, 0.0) for c in CATEGORIES])  # index cat + 1
_IS_SUBJECT = np.array([False] + [c in SUBJECT_CATEGORIES for c in CATEGORIES])  # index cat + 1
_FLOOR_CEIL = (CATEGORY_ID["floor"], CATEGORY_ID["ceiling"])

TERM_NAMES = ("subject_area", "rule_of_thirds", "visual_balance", "truncation", "main_subject", "clutter",
              "depth_layering", "clearance", "openness", "exposure", "colourfulness")

# --- Term parameters (fixed; they enter Rater.hash through RATER_VERSION) ------------------
THIRDS_SIGMA = 0.14  # std of the rule-of-thirds Gaussian, in frame units (Liu et al.: 0.17)
BALANCE_SIGMA = 0.12  # std of the balance Gaussian, in frame units
BALANCE_VERTICAL = 0.25  # vertical offsets count less: a level camera puts furniture low
MASS_CONFIDENCE = 0.04  # salient mass below which placement terms fade out (smoothly)
BOTTOM_CUT_WEIGHT = 0.5  # foreground furniture cut by the bottom edge is common and mild
BORDER_BAND = 0.03  # width of the edge band of the truncation term, share of the shorter side
NEAR_M = (0.6, 1.0)  # depth ramp of a "near" pixel: 1 at <= 0.6 m, 0 at >= 1.0 m (0.5 at 0.8)
DEPTH_BIN_CENTRES_M = (1.0, 2.0, 3.5, 6.0)  # foreground, middle, background, far (log-spaced)
FAR_FILL_M = 20.0  # depth given to pixels that hit nothing (or are not finite)
LUMA = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709 weights on the gamma-encoded values


def smoothstep(e0: float, e1: float, x):
    """0 below ``e0``, 1 above ``e1``, cubic (C1) in between; works on arrays."""
    t = np.clip((np.asarray(x, dtype=np.float64) - e0) / (e1 - e0), 0.0, 1.0)
    out = t * t * (3.0 - 2.0 * t)
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class RaterWeights:
    """Base weights of the terms and the mapping to the AVA scale (see the module docstring)."""

    subject_area: float = 0.8
    rule_of_thirds: float = 1.5
    visual_balance: float = 1.0
    truncation: float = 1.5
    main_subject: float = 1.0
    clutter: float = 0.75
    depth_layering: float = 1.0
    clearance: float = 0.75
    openness: float = 0.5
    exposure: float = 0.5
    colourfulness: float = 0.3
    offset: float = 0.35  # q = offset + gain * weighted mean of the terms
    gain: float = 0.45
    near_penalty: float = 0.2  # score factor lost to a frame full of near (< 0.8 m) pixels
    exposure_penalty: float = 0.7  # score factor lost to a fully failed exposure term

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"RaterWeights.{f.name} must be a finite number >= 0, got {v!r}")
        if sum(getattr(self, t) for t in TERM_NAMES) <= 0:
            raise ValueError("RaterWeights: at least one term weight must be > 0")
        if self.near_penalty > 1 or self.exposure_penalty > 1:
            raise ValueError("RaterWeights: near_penalty and exposure_penalty must be <= 1")

    def term_weights(self) -> dict[str, float]:
        return {t: float(getattr(self, t)) for t in TERM_NAMES}


# ------------------------------------------------------------------------------ views
def crop_view(view: View, box) -> View:
    """The part of ``view`` inside ``box = (x1, y1, x2, y2)`` (pixels, x2 and y2 exclusive).

    Every array (RGB, depth, segmentation) is cut the same way; the pose and exposure are
    kept. The box must lie inside the view and be at least 1 pixel wide and high.
    """
    h, w = view.rgb.shape[:2]
    try:
        x1, y1, x2, y2 = (int(round(float(b))) for b in box)
    except (TypeError, ValueError):
        raise ValueError(f"crop box must be (x1, y1, x2, y2), got {box!r}") from None
    if not (0 <= x1 < x2 <= w and 0 <= y1 < y2 <= h):
        raise ValueError(f"crop box {(x1, y1, x2, y2)} is not inside the {w}x{h} view (0 <= x1 < x2 <= {w}, "
                         f"0 <= y1 < y2 <= {h})")

    def cut(a):
        return None if a is None else np.ascontiguousarray(a[y1:y2, x1:x2])

    return View(cut(view.rgb), cut(view.depth), cut(view.object_id), cut(view.category_id), view.pose,
                view.exposure)


@dataclass
class ViewAnalysis:
    """Per-view quantities shared by the terms (computed once by :func:`analyse`)."""

    h: int
    w: int
    subject_share: float  # share of pixels on SUBJECT_CATEGORIES
    # per visible object (arrays of equal length)
    n: np.ndarray  # pixel count
    share: np.ndarray  # pixel share of the frame
    cu: np.ndarray  # centroid, normalised x in (0, 1)
    cv: np.ndarray  # centroid, normalised y in (0, 1) (0 = top)
    cut: np.ndarray  # weighted border pixels / sqrt(n), clipped to 1
    interest: np.ndarray
    is_subject: np.ndarray
    near_share: float
    depth_hist: np.ndarray  # soft histogram over DEPTH_BIN_CENTRES_M of non-floor/ceiling pixels
    depth_q90: float
    lum_mean: float
    lum_q99: float
    clip_hi: float
    clip_lo: float
    colourfulness_m: float  # Hasler-Suesstrunk M on the 0..255 scale

    @property
    def mass(self) -> np.ndarray:
        """Saliency mass of each object: interest x pixel share."""
        return self.interest * self.share


def _check_view(view) -> None:
    if isinstance(view, ViewAnalysis):
        return
    for name in ("rgb", "depth", "object_id", "category_id"):
        if getattr(view, name, None) is None:
            raise ValueError(f"the rater needs a View with rgb, depth and segmentation; {name} is missing "
                             "(render with Renderer.render(pose, depth=True, segmentation=True))")
    if view.rgb.ndim != 3 or view.rgb.shape[2] != 3:
        raise ValueError(f"view.rgb must be (H, W, 3), got {view.rgb.shape}")
    for name in ("depth", "object_id", "category_id"):
        if getattr(view, name).shape != view.rgb.shape[:2]:
            raise ValueError(f"view.{name} has shape {getattr(view, name).shape}, rgb {view.rgb.shape[:2]}")


def analyse(view: View) -> ViewAnalysis:
    """Compute the shared per-view quantities of a View (any size, crops included)."""
    if isinstance(view, ViewAnalysis):
        return view
    _check_view(view)
    h, w = view.rgb.shape[:2]
    npx = h * w
    cat = view.category_id.astype(np.int64)
    oid = view.object_id.astype(np.int64)
    cat1 = np.clip(cat + 1, 0, len(_INTEREST) - 1)
    subject_px = _IS_SUBJECT[cat1]
    subject_share = float(subject_px.mean())

    # per-object pixel counts, centroids and border contacts
    flat = oid.ravel()
    valid = flat >= 0
    ids = flat[valid]
    if ids.size:
        k = int(ids.max()) + 1
        n = np.bincount(ids, minlength=k).astype(np.float64)
        jj, ii = np.meshgrid((np.arange(w) + 0.5) / w, (np.arange(h) + 0.5) / h)
        su = np.bincount(ids, weights=jj.ravel()[valid], minlength=k)
        sv = np.bincount(ids, weights=ii.ravel()[valid], minlength=k)
        cat_of = np.zeros(k, dtype=np.int64)
        cat_of[ids] = cat1.ravel()[valid]

        # border contact: pixels in a band along each edge, weighted 1 at the edge falling
        # linearly to 0 at the band's inner side, normalised so a band counts as one line
        band = max(1, int(round(BORDER_BAND * min(h, w))))
        bw = (band - np.arange(band)) / band
        bw = bw / bw.sum()
        b = np.zeros(k)
        for side, weight in (("left", 1.0), ("right", 1.0), ("top", 1.0), ("bottom", BOTTOM_CUT_WEIGHT)):
            for d in range(min(band, w if side in ("left", "right") else h)):
                line = {"left": oid[:, d], "right": oid[:, w - 1 - d], "top": oid[d, :], "bottom": oid[h - 1 - d, :]}[side]
                line = line[line >= 0]
                if line.size:
                    b += weight * bw[d] * np.bincount(line, minlength=k)[:k]
        present = n > 0
        n, su, sv, cat_of, b = n[present], su[present], sv[present], cat_of[present], b[present]
        cu, cv = su / n, sv / n
        cut = np.minimum(1.0, b / np.sqrt(n))
        interest, is_subject = _INTEREST[cat_of], _IS_SUBJECT[cat_of]
    else:
        n = cu = cv = cut = interest = np.zeros(0)
        is_subject = np.zeros(0, dtype=bool)

    # depth
    d = np.nan_to_num(view.depth.astype(np.float64), nan=FAR_FILL_M, posinf=FAR_FILL_M, neginf=0.0)
    d = np.clip(d, 0.0, 1e3)
    d = np.where(oid >= 0, d, FAR_FILL_M)  # nothing hit: far
    near_w = np.clip((NEAR_M[1] - d) / (NEAR_M[1] - NEAR_M[0]), 0.0, 1.0)
    near_share = float(near_w.mean())
    layer_px = ~np.isin(cat, _FLOOR_CEIL)
    dl = d[layer_px]
    if dl.size:
        x = np.log(np.maximum(dl, 0.05))
        c = np.log(np.array(DEPTH_BIN_CENTRES_M))
        pos = np.interp(x, c, np.arange(len(c)))  # fractional bin index, clamped at the ends
        lo = np.floor(pos).astype(np.int64)
        frac = pos - lo
        hi = np.minimum(lo + 1, len(c) - 1)
        hist = np.bincount(lo, weights=1 - frac, minlength=len(c)) + np.bincount(hi, weights=frac, minlength=len(c))
        depth_hist = hist / hist.sum()
    else:
        depth_hist = np.zeros(len(DEPTH_BIN_CENTRES_M))
    depth_q90 = float(np.percentile(d, 90))

    # luminance and colour
    rgb = view.rgb.astype(np.float64)
    y = rgb @ LUMA / 255.0
    lum_mean = float(y.mean())
    lum_q99 = float(np.percentile(y, 99))
    mx = view.rgb.max(axis=2)
    clip_hi = float((mx >= 250).mean())
    clip_lo = float((mx <= 8).mean())
    rg = rgb[..., 0] - rgb[..., 1]
    yb = 0.5 * (rgb[..., 0] + rgb[..., 1]) - rgb[..., 2]
    cm = math.sqrt(rg.var() + yb.var()) + 0.3 * math.sqrt(rg.mean() ** 2 + yb.mean() ** 2)

    return ViewAnalysis(h, w, subject_share, n, n / npx, cu, cv, cut, interest, is_subject, near_share, depth_hist,
                        depth_q90, lum_mean, lum_q99, clip_hi, clip_lo, float(cm))


# ------------------------------------------------------------------------------ terms
def subject_area(view) -> float:
    """Share ``a`` of pixels on furniture/decor (SUBJECT_CATEGORIES), middle range preferred:

    ``t = (1 - exp(-a / 0.12)) * (1 - 0.8 * smoothstep(0.6, 1.0, a))``

    0 for a bare wall, 0.71 at a = 0.15, 0.92 at 0.3, falling for extreme close-ups.
    """
    a = analyse(view).subject_share
    return float((1 - math.exp(-a / 0.12)) * (1 - 0.8 * smoothstep(0.6, 1.0, a)))


def _confidence(an: ViewAnalysis) -> float:
    return smoothstep(0.0, MASS_CONFIDENCE, float(an.mass.sum()))


def rule_of_thirds(view) -> float:
    """Liu et al. (2010) point term: saliency-mass weighted Gaussian of the distance ``D_o``
    from each object's centroid to the nearest third intersection (normalised frame units):

    ``t = conf * sum_o M_o exp(-D_o^2 / (2 s^2)) / sum_o M_o``,  s = THIRDS_SIGMA = 0.14,

    ``M_o`` = interest(category) x pixel share; ``conf = smoothstep(0, 0.04, sum M)`` fades
    the term out (continuously) when hardly anything salient is in view.
    """
    an = analyse(view)
    m = an.mass
    if m.sum() <= 0:
        return 0.0
    du = np.minimum(np.abs(an.cu - 1 / 3), np.abs(an.cu - 2 / 3))
    dv = np.minimum(np.abs(an.cv - 1 / 3), np.abs(an.cv - 2 / 3))
    g = np.exp(-(du**2 + dv**2) / (2 * THIRDS_SIGMA**2))
    return float(_confidence(an) * (m * g).sum() / m.sum())


def visual_balance(view) -> float:
    """Liu et al. (2010) balance: the centre of visual mass ``c = sum M_o c_o / sum M_o`` should
    sit near the frame centre:

    ``t = conf * exp(-(dx^2 + 0.25 dy^2) / (2 s^2))``,  (dx, dy) = c - (0.5, 0.5), s = 0.12.

    Vertical offsets count a quarter: a level camera always sees furniture low in the frame.
    """
    an = analyse(view)
    m = an.mass
    if m.sum() <= 0:
        return 0.0
    dx = (m * an.cu).sum() / m.sum() - 0.5
    dy = (m * an.cv).sum() / m.sum() - 0.5
    return float(_confidence(an) * math.exp(-(dx**2 + BALANCE_VERTICAL * dy**2) / (2 * BALANCE_SIGMA**2)))


def truncation(view) -> float:
    """Subjects cut by the frame edge. ``b_side`` counts an object's pixels in a band along
    each edge (3 % of the shorter side, weighted 1 at the edge falling linearly inwards, the
    weights summing to 1: a band counts like one border line, and an object that stops just
    short of the edge counts a little, so 1-5 px crops change little). For each visible
    subject ``o`` with ``n_o`` pixels,
    ``cut_o = min(1, (b_left + b_right + b_top + 0.5 b_bottom) / sqrt(n_o))`` (its pixels on the
    border relative to its linear size: 1 = cut along a whole side), then

    ``P = sum_o M_o cut_o / (sum_o M_o + 0.01)``,  ``t = conf * (1 - P) + (1 - conf) * 0.5``

    so large salient objects cut hard cost most; with nothing salient in view the term is a
    neutral 0.5 (nothing is cut, but nothing is framed either).
    """
    an = analyse(view)
    m = an.mass * an.is_subject
    conf = smoothstep(0.0, MASS_CONFIDENCE, float(m.sum()))
    p = float((m * an.cut).sum() / (m.sum() + 0.01))
    return float(conf * (1 - p) + (1 - conf) * 0.5)


def main_subject(view) -> float:
    """A clear main subject: the object ``o*`` with the largest saliency mass ``M_max`` should be
    of a useful size (not a speck, not the whole frame), dominate the others and be whole:

    ``t = smoothstep(0.01, 0.08, M_max) * (1 - smoothstep(0.45, 0.85, share_o*))``
    ``    * (0.4 + 0.6 M_max / sum_o M_o) * (1 - 0.6 cut_o*)``   (cut as in :func:`truncation`)
    """
    an = analyse(view)
    m = an.mass
    if m.sum() <= 0:
        return 0.0
    k = int(np.argmax(m))
    mmax = float(m[k])
    size = smoothstep(0.01, 0.08, mmax) * (1 - smoothstep(0.45, 0.85, float(an.share[k])))
    return float(size * (0.4 + 0.6 * mmax / m.sum()) * (1 - 0.6 * float(an.cut[k])))


def clutter(view) -> float:
    """A moderate number of distinct visible subjects. Soft count
    ``N = sum_o smoothstep(0.002, 0.012, share_o)`` over subjects, then a log-normal bump:

    ``t = exp(-ln((N + 1) / 5)^2 / (2 * 0.5^2))``  (1 at N = 4; 0.25 at N = 1; 0.45 at N = 9)
    """
    an = analyse(view)
    nn = float(smoothstep(0.002, 0.012, an.share[an.is_subject]).sum()) if an.share.size else 0.0
    return float(math.exp(-math.log((nn + 1) / 5) ** 2 / (2 * 0.5**2)))


def depth_layering(view) -> float:
    """Foreground / middle / background layering: normalised entropy of the soft histogram
    (linear interpolation in log depth) of the depths of all pixels but floor and ceiling over
    bins centred at 1, 2, 3.5 and 6 m:  ``t = -sum_k p_k ln p_k / ln 4``.

    A bare wall is one layer (0); furniture before a wall with a doorway beyond is three or four.
    """
    p = analyse(view).depth_hist
    p = p[p > 0]
    return float(np.clip(-(p * np.log(p)).sum() / math.log(len(DEPTH_BIN_CENTRES_M)), 0.0, 1.0)) if p.size else 0.0


def near_share(view) -> float:
    """Share of near pixels, each weighted ``clip((1.0 - d) / 0.4, 0, 1)`` (1 at <= 0.6 m, 0.5 at
    0.8 m, 0 beyond 1 m); pixels that hit nothing are far."""
    return analyse(view).near_share


def clearance(view) -> float:
    """No wall or obstacle close to the lens: ``t = 1 - near_share`` (see :func:`near_share`)."""
    return float(1.0 - analyse(view).near_share)


def openness(view) -> float:
    """A deep view (through a doorway, along a room): ``t = smoothstep(1.8, 4.5, q90)`` with
    ``q90`` the 90th percentile of depth (m)."""
    return smoothstep(1.8, 4.5, analyse(view).depth_q90)


def exposure(view) -> float:
    """Exposure from luminance ``Y`` (Rec. 709 weights on the gamma-encoded 0..1 values):

    ``t = smoothstep(0.10, 0.38, mean Y) * smoothstep(0.22, 0.55, q99 Y)``   (not too dark,
    highlights used) ``* (1 - smoothstep(0.72, 0.95, mean Y))``             (not washed out)
    ``* (1 - smoothstep(0.03, 0.30, c_hi)) * (1 - smoothstep(0.10, 0.50, c_lo))``  (clipping)

    with ``c_hi`` the share of pixels with a channel >= 250, ``c_lo`` with all channels <= 8.
    The ranges follow the renderer's moods (x1 mean Y 0.24-0.84, q99 0.35-1.0): gain x0.5
    halves both means and highlights, gain x4 clips most pixels.
    """
    an = analyse(view)
    under = smoothstep(0.10, 0.38, an.lum_mean) * smoothstep(0.22, 0.55, an.lum_q99)
    over = 1 - smoothstep(0.72, 0.95, an.lum_mean)
    clip = (1 - smoothstep(0.03, 0.30, an.clip_hi)) * (1 - smoothstep(0.10, 0.50, an.clip_lo))
    return float(under * over * clip)


def colourfulness(view) -> float:
    """Hasler and Suesstrunk (2003): ``M = sqrt(s_rg^2 + s_yb^2) + 0.3 sqrt(m_rg^2 + m_yb^2)``,
    rg = R - G, yb = (R + G) / 2 - B on 0..255; soft-saturated ``t = 1 - exp(-M / 30)``."""
    return float(1 - math.exp(-analyse(view).colourfulness_m / 30.0))


TERMS = {
    "subject_area": subject_area, "rule_of_thirds": rule_of_thirds, "visual_balance": visual_balance,
    "truncation": truncation, "main_subject": main_subject, "clutter": clutter, "depth_layering": depth_layering,
    "clearance": clearance, "openness": openness, "exposure": exposure, "colourfulness": colourfulness,
}
assert tuple(TERMS) == TERM_NAMES


def compute_terms(view) -> dict[str, float]:
    """Every term of a View (or a :class:`ViewAnalysis`), plus ``near_share`` and
    ``subject_share`` (the raw quantities behind the penalty and the "furnished" filter)."""
    an = analyse(view)
    out = {name: fn(an) for name, fn in TERMS.items()}
    out["near_share"] = an.near_share
    out["subject_share"] = an.subject_share
    return out


# ------------------------------------------------------------------------------ rater
class Rater:
    """The noiseless simulated rater: ``Rater(weights).score(view)`` on the AVA 1..10 scale."""

    def __init__(self, weights: RaterWeights | None = None):
        self.weights = weights if weights is not None else RaterWeights()
        if not isinstance(self.weights, RaterWeights):
            raise TypeError(f"weights must be a RaterWeights, got {type(self.weights).__name__}")
        tw = self.weights.term_weights()
        self._names = tuple(tw)
        self._w = np.array([tw[k] for k in self._names])
        self._w = self._w / self._w.sum()

    @property
    def hash(self) -> str:
        """Stable short hex of the formulas' version, the weights and the category interests."""
        rec = {"version": RATER_VERSION, "weights": asdict(self.weights), "interest": CATEGORY_INTEREST}
        return hashlib.sha256(json.dumps(rec, sort_keys=True).encode()).hexdigest()[:12]

    def terms(self, view) -> dict[str, float]:
        """Every term (see :func:`compute_terms`)."""
        return compute_terms(view)

    def score_from_terms(self, terms: dict) -> float:
        """The score from a :meth:`terms` dict (cheap: lets many raters share one analysis)."""
        wt = self.weights
        q = wt.offset + wt.gain * float(sum(w * terms[k] for w, k in zip(self._w, self._names)))
        factor = (1 - wt.near_penalty * smoothstep(0.25, 0.8, terms["near_share"])) * (
            1 - wt.exposure_penalty * (1 - terms["exposure"]))
        return float(1 + 9 * min(max(q * factor, 0.0), 1.0))

    def score(self, view) -> float:
        """Noiseless expected score on the AVA 1..10 scale."""
        return self.score_from_terms(compute_terms(view))

    def __repr__(self) -> str:
        return f"Rater(hash={self.hash})"


class Panel:
    """A panel of simulated human raters around a base :class:`RaterWeights`.

    Rater ``r`` has term weights ``w_i * exp(weight_jitter * z_ri)`` (log-normal, z ~ N(0, 1))
    and a bias ``b_r ~ N(0, bias_sd)``; each judgement adds noise ``N(0, noise)``.

    * :meth:`votes`: AVA-like vote counts of scores 1..10 (``round(s_r + b_r + e)``, clipped);
    * :meth:`compare`: a preference between two views with ties (noise ``compare_noise`` per
      view; a tie when the noisy difference is within ``tie_margin``);
    * :meth:`crop_scores`: CPC-like integer scores 1..5 of crops,
      ``round(3 + crop_gain * (s_r + b_r - crop_centre) + e)`` with ``e ~ N(0, crop_noise)``,
      clipped to 1..5. The real CPC raw annotations use 1..5 (Wei et al. 2018); check your copy.

    With the defaults an AVA-like image's votes have a standard deviation of about 1.36
    (AVA: ~1.4) and their mean correlates 0.97-0.98 (Spearman) with the noiseless score;
    CPC-like crop means (6 annotators) have a within-image standard deviation of ~0.54 and
    pairs at least 0.5 apart agree with the noiseless order 94 % of the time.
    """

    def __init__(self, n_raters: int = 60, seed: int = 0, base: RaterWeights | None = None,
                 weight_jitter: float = 0.35, bias_sd: float = 0.4, noise: float = 1.3,
                 compare_noise: float = 0.5, tie_margin: float = 0.25, crop_gain: float = 1.5,
                 crop_centre: float = 6.0, crop_noise: float = 0.6):
        if not isinstance(n_raters, (int, np.integer)) or n_raters < 1:
            raise ValueError(f"n_raters must be a positive integer, got {n_raters!r}")
        for name, v in (("weight_jitter", weight_jitter), ("bias_sd", bias_sd), ("noise", noise),
                        ("compare_noise", compare_noise), ("tie_margin", tie_margin), ("crop_gain", crop_gain),
                        ("crop_noise", crop_noise)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"Panel {name} must be a finite number >= 0, got {v!r}")
        self.base = base if base is not None else RaterWeights()
        self.seed = int(seed)
        self.params = dict(n_raters=int(n_raters), seed=self.seed, weight_jitter=float(weight_jitter),
                           bias_sd=float(bias_sd), noise=float(noise), compare_noise=float(compare_noise),
                           tie_margin=float(tie_margin), crop_gain=float(crop_gain), crop_centre=float(crop_centre),
                           crop_noise=float(crop_noise))
        rng = np.random.default_rng([0xA7, self.seed])
        self.raters = []
        for _ in range(int(n_raters)):
            z = rng.normal(size=len(TERM_NAMES))
            jit = {t: getattr(self.base, t) * float(np.exp(weight_jitter * zi)) for t, zi in zip(TERM_NAMES, z)}
            self.raters.append(Rater(replace(self.base, **jit)))
        self.bias = rng.normal(0.0, bias_sd, int(n_raters))
        self.noise = float(noise)
        self.compare_noise, self.tie_margin = float(compare_noise), float(tie_margin)
        self.crop_gain, self.crop_centre, self.crop_noise = float(crop_gain), float(crop_centre), float(crop_noise)
        self.base_rater = Rater(self.base)
        self._wmat = None

    def __len__(self) -> int:
        return len(self.raters)

    @property
    def hash(self) -> str:
        rec = {"base": self.base_rater.hash, **self.params}
        return hashlib.sha256(json.dumps(rec, sort_keys=True).encode()).hexdigest()[:12]

    def rater_scores(self, view_or_terms) -> np.ndarray:
        """Every panel rater's noiseless score (without bias) of a view or a terms dict.

        Vectorised over raters; equal to ``[r.score_from_terms(terms) for r in self.raters]``."""
        terms = view_or_terms if isinstance(view_or_terms, dict) else compute_terms(view_or_terms)
        if self._wmat is None:
            self._wmat = np.stack([r._w for r in self.raters])
            self._wnames = self.raters[0]._names
        t = np.array([terms[k] for k in self._wnames])
        b = self.base
        q = b.offset + b.gain * (self._wmat @ t)
        factor = (1 - b.near_penalty * smoothstep(0.25, 0.8, terms["near_share"])) * (
            1 - b.exposure_penalty * (1 - terms["exposure"]))
        return 1 + 9 * np.clip(q * factor, 0.0, 1.0)

    def votes(self, view, n_votes: int, rng: np.random.Generator) -> np.ndarray:
        """AVA-like vote counts: int array of 10 counts for scores 1..10, summing to ``n_votes``.

        Each vote comes from a panel rater drawn uniformly (with replacement)."""
        if not isinstance(n_votes, (int, np.integer)) or n_votes < 1:
            raise ValueError(f"n_votes must be a positive integer, got {n_votes!r}")
        s = self.rater_scores(view)
        who = rng.integers(0, len(self.raters), int(n_votes))
        v = np.clip(np.rint(s[who] + self.bias[who] + self.noise * rng.normal(size=int(n_votes))), 1, 10)
        return np.bincount(v.astype(np.int64) - 1, minlength=10).astype(np.int64)

    def compare(self, view_a, view_b, rng: np.random.Generator, rater: int | None = None) -> str:
        """'a', 'b' or 'tie': one rater's (random unless given) noisy judgement of a pair."""
        r = int(rng.integers(0, len(self.raters))) if rater is None else int(rater)
        if not 0 <= r < len(self.raters):
            raise ValueError(f"rater must be in 0..{len(self.raters) - 1}, got {rater}")
        sa = self.raters[r].score(view_a) + self.compare_noise * rng.normal()
        sb = self.raters[r].score(view_b) + self.compare_noise * rng.normal()
        d = sa - sb
        return "a" if d > self.tie_margin else "b" if d < -self.tie_margin else "tie"

    def crop_scores(self, view, boxes, n_annotators: int, rng: np.random.Generator) -> np.ndarray:
        """CPC-like integer scores 1..5: int array (n_annotators, len(boxes)).

        The annotators are distinct panel raters (drawn without replacement while the panel
        is large enough); every annotator scores every crop ``crop_view(view, box)``."""
        return self.crop_scores_from_terms([compute_terms(crop_view(view, b)) for b in boxes], n_annotators, rng)

    def crop_scores_from_terms(self, crop_terms, n_annotators: int, rng: np.random.Generator) -> np.ndarray:
        """:meth:`crop_scores` from the crops' terms dicts (computed once by the caller)."""
        if isinstance(n_annotators, bool) or not isinstance(n_annotators, (int, np.integer)) or n_annotators < 1:
            raise ValueError(f"n_annotators must be a positive integer, got {n_annotators!r}")
        who = rng.choice(len(self.raters), int(n_annotators), replace=n_annotators > len(self.raters))
        if not len(crop_terms):
            return np.zeros((int(n_annotators), 0), dtype=np.int64)
        s = np.stack([self.rater_scores(t)[who] for t in crop_terms], axis=1) + self.bias[who][:, None]
        out = 3 + self.crop_gain * (s - self.crop_centre) + self.crop_noise * rng.normal(size=s.shape)
        return np.clip(np.rint(out), 1, 5).astype(np.int64)


# ------------------------------------------------------------------------------ pixel baseline
PIXEL_STAT_NAMES = ("lum_mean", "lum_std", "lum_p95_p5", "colourfulness", "saturation_mean", "gradient_energy") + tuple(
    f"lum_grid_{r}{c}" for r in range(3) for c in range(3))


def pixel_statistics(rgb: np.ndarray) -> np.ndarray:
    """Global pixel statistics of a uint8 RGB image (float64, :data:`PIXEL_STAT_NAMES`):
    mean, std and 5-95 % range of luminance, Hasler-Suesstrunk colourfulness / 100, mean HSV
    saturation, gradient energy (mean |grad Y|, x 10), and the mean luminance of a 3x3 grid."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be (H, W, 3), got {rgb.shape}")
    f = rgb.astype(np.float64) / 255.0
    y = f @ LUMA
    p5, p95 = np.percentile(y, (5, 95))
    rg = f[..., 0] - f[..., 1]
    yb = 0.5 * (f[..., 0] + f[..., 1]) - f[..., 2]
    cm = math.sqrt(rg.var() + yb.var()) + 0.3 * math.sqrt(rg.mean() ** 2 + yb.mean() ** 2)
    mx, mn = f.max(axis=2), f.min(axis=2)
    sat = np.where(mx > 1e-6, (mx - mn) / np.maximum(mx, 1e-6), 0.0)
    gx = np.diff(y, axis=1) if y.shape[1] > 1 else np.zeros((y.shape[0], 1))
    gy = np.diff(y, axis=0) if y.shape[0] > 1 else np.zeros((1, y.shape[1]))
    grad = 0.5 * (np.abs(gx).mean() + np.abs(gy).mean()) * 10
    h, w = y.shape
    rows = np.array_split(np.arange(h), 3)
    cols = np.array_split(np.arange(w), 3)
    grid = [y[np.ix_(r, c)].mean() if r.size and c.size else y.mean() for r in rows for c in cols]
    return np.array([y.mean(), y.std(), p95 - p5, cm * 255 / 100, sat.mean(), grad, *grid], dtype=np.float64)


class PixelBaseline:
    """Degree-2 polynomial ridge regression on :func:`pixel_statistics` (the control that a
    learned model must beat). ``fit(X, y)`` picks the ridge strength by 4-fold CV."""

    def __init__(self, alphas=(0.1, 1.0, 10.0, 100.0)):
        self.alphas = tuple(alphas)

    @staticmethod
    def _poly(z: np.ndarray) -> np.ndarray:
        iu = np.triu_indices(z.shape[1])
        quad = (z[:, :, None] * z[:, None, :])[:, iu[0], iu[1]]
        return np.concatenate([z, quad], axis=1)

    def _design(self, x):
        z = (np.asarray(x, dtype=np.float64) - self.mu) / self.sd
        p = self._poly(z)
        return (p - self.pmu) / self.psd

    @staticmethod
    def _solve(p, y, alpha):
        a = p.T @ p + alpha * np.eye(p.shape[1])
        return np.linalg.solve(a, p.T @ (y - y.mean())), y.mean()

    def fit(self, x, y) -> PixelBaseline:
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        if x.ndim != 2 or len(x) != len(y) or len(y) < 8:
            raise ValueError(f"need X (n, d) and y (n,) with n >= 8; got {x.shape} and {y.shape}")
        self.mu, self.sd = x.mean(0), x.std(0) + 1e-9
        p0 = self._poly((x - self.mu) / self.sd)
        self.pmu, self.psd = p0.mean(0), p0.std(0) + 1e-9
        p = (p0 - self.pmu) / self.psd
        folds = np.arange(len(y)) % 4
        best = None
        for a in self.alphas:
            err = 0.0
            for k in range(4):
                tr, te = folds != k, folds == k
                beta, b0 = self._solve(p[tr], y[tr], a)
                err += float(((p[te] @ beta + b0 - y[te]) ** 2).sum())
            if best is None or err < best[0]:
                best = (err, a)
        self.alpha = best[1]
        self.beta, self.b0 = self._solve(p, y, self.alpha)
        return self

    def predict(self, x) -> np.ndarray:
        return self._design(x) @ self.beta + self.b0


def spearman(a, b) -> float:
    """Spearman rank correlation (average ranks for ties)."""
    from scipy.stats import spearmanr

    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if len(a) < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return float("nan")
    return float(spearmanr(a, b).statistic)


def small_margin_pairs(scores, groups, lo: float = 0.3, hi: float = 1.0, mask=None, max_pairs: int | None = None,
                       rng: np.random.Generator | None = None) -> np.ndarray:
    """Index pairs (i, j), i < j, within the same group, ``lo <= |s_i - s_j| <= hi`` (optionally
    restricted to ``mask``; subsampled to ``max_pairs`` with ``rng``). Shape (n_pairs, 2)."""
    s, g = np.asarray(scores, dtype=np.float64), np.asarray(groups)
    keep = np.ones(len(s), bool) if mask is None else np.asarray(mask, bool)
    out = []
    for grp in np.unique(g[keep]):
        idx = np.flatnonzero(keep & (g == grp))
        if len(idx) < 2:
            continue
        i, j = np.triu_indices(len(idx), 1)
        d = np.abs(s[idx[i]] - s[idx[j]])
        sel = (d >= lo) & (d <= hi)
        out.append(np.stack([idx[i[sel]], idx[j[sel]]], axis=1))
    pairs = np.concatenate(out) if out else np.zeros((0, 2), dtype=np.int64)
    if max_pairs is not None and len(pairs) > max_pairs:
        rng = rng if rng is not None else np.random.default_rng(0)
        pairs = pairs[np.sort(rng.choice(len(pairs), max_pairs, replace=False))]
    return pairs


def pair_accuracy(pred, scores, pairs) -> float:
    """Share of pairs whose predicted order matches the score order (a predicted tie counts 0.5)."""
    pairs = np.asarray(pairs)
    if len(pairs) == 0:
        return float("nan")
    p, s = np.asarray(pred, dtype=np.float64), np.asarray(scores, dtype=np.float64)
    dp = np.sign(p[pairs[:, 0]] - p[pairs[:, 1]])
    ds = np.sign(s[pairs[:, 0]] - s[pairs[:, 1]])
    return float(np.mean(np.where(dp == 0, 0.5, dp == ds)))


# ------------------------------------------------------------------------------ calibration
FURNISHED_SHARE = 0.15  # views with at least this furniture share are "furnished"
BARE_WALL_SHARE = 0.01  # views with less are "bare walls"


def _resolve_scenes(scenes):
    from ..world import make_scene, split_seeds

    if isinstance(scenes, str):
        fam, seeds = split_seeds(scenes)
        return [make_scene(fam, s) for s in seeds]
    out = []
    for s in scenes:
        if hasattr(s, "compile"):
            out.append(s)
        else:
            fam, seed = s
            out.append(make_scene(fam, int(seed)))
    if not out:
        raise ValueError("calibration needs at least one scene")
    return out


def sample_views(scenes, n_views: int, size: int = 128, seed: int = 0, progress: bool = False):
    """``n_views`` random navigable views spread evenly over ``scenes`` (Scenes, (family,
    seed) pairs or a split name). Yields ``(scene_index, scene, pose, View)``."""
    from tqdm.auto import tqdm

    from ..world.navigation import Navigator
    from ..world.render import Renderer

    scenes = _resolve_scenes(scenes)
    counts = [n_views // len(scenes) + (1 if k < n_views % len(scenes) else 0) for k in range(len(scenes))]
    bar = tqdm(total=n_views, desc="views", disable=not progress)
    for k, (scene, c) in enumerate(zip(scenes, counts)):
        if c == 0:
            continue
        nav = Navigator(scene)
        rng = np.random.default_rng([seed, k, scene.seed])
        with Renderer(scene, size, size) as r:
            for _ in range(c):
                pose = nav.sample_pose(rng)
                yield k, scene, pose, r.render(pose)
                bar.update(1)
    bar.close()


def calibration_report(scenes, n_views: int = 1500, size: int = 128, seed: int = 0, rater: Rater | None = None,
                       progress: bool = False, keep_views: bool = False) -> dict:
    """Score distribution of random views and how much a pixel-statistics baseline explains.

    The :class:`PixelBaseline` is fitted on a random half of the views and tested on the
    other half: Spearman overall and on furnished views (furniture share >= 0.15), and the
    pair accuracy on within-scene pairs of furnished test views whose rater scores differ by
    0.3-1.0. With ``keep_views`` the report also holds ``"views"`` (the View objects).
    """
    rater = rater if rater is not None else Rater()
    rows, feats, views = [], [], []
    for k, scene, pose, view in sample_views(scenes, n_views, size, seed, progress):
        t = rater.terms(view)
        rows.append({"scene": scene.name, "scene_index": k, "pose": pose.to_dict(), "score": rater.score_from_terms(t),
                     **t})
        feats.append(pixel_statistics(view.rgb))
        if keep_views:
            views.append(view)
    s = np.array([r["score"] for r in rows])
    fs = np.array([r["subject_share"] for r in rows])
    g = np.array([r["scene_index"] for r in rows])
    x = np.stack(feats)
    furnished, bare = fs >= FURNISHED_SHARE, fs < BARE_WALL_SHARE
    per_scene = {}
    for k in np.unique(g):
        m = g == k
        per_scene[rows[int(np.flatnonzero(m)[0])]["scene"]] = {"n": int(m.sum()), "mean": float(s[m].mean()),
                                                              "std": float(s[m].std())}
    rng = np.random.default_rng([seed, 99])
    perm = rng.permutation(len(s))
    train, test = np.zeros(len(s), bool), np.zeros(len(s), bool)
    train[perm[: len(s) // 2]] = True
    test[perm[len(s) // 2:]] = True
    base = PixelBaseline().fit(x[train], s[train])
    pred = np.full(len(s), np.nan)
    pred[test] = base.predict(x[test])
    pairs = small_margin_pairs(s, g, 0.3, 1.0, mask=test & furnished)
    pairs_all = small_margin_pairs(s, g, 0.3, 1.0, mask=test)
    ft = test & furnished
    term_stats = {}
    for name in TERM_NAMES:
        tv = np.array([r[name] for r in rows])
        term_stats[name] = {"mean": float(tv.mean()), "std": float(tv.std()),
                            "spearman_with_score": spearman(tv, s),
                            "spearman_with_score_furnished": spearman(tv[furnished], s[furnished])}
    rep = {
        "rater_hash": rater.hash,
        "n_views": len(s),
        "size": size,
        "scores": {"mean": float(s.mean()), "std": float(s.std()), "min": float(s.min()), "max": float(s.max()),
                   "percentiles": {str(p): float(np.percentile(s, p)) for p in (1, 5, 10, 25, 50, 75, 90, 95, 99)}},
        "per_scene": per_scene,
        "scene_std_mean": float(np.mean([v["std"] for v in per_scene.values()])),
        # share of a scene's views above its mean + std (the paper's tau; Gibson: ~13 % beat
        # the local tau) and the skewness of the scores (0 = symmetric; < 0: a tail of bad views)
        "above_scene_mean_plus_std": float(np.mean([np.mean(s[g == k] > s[g == k].mean() + s[g == k].std())
                                                    for k in np.unique(g)])),
        "skewness": float(((s - s.mean()) ** 3).mean() / max(s.std(), 1e-12) ** 3),
        "scene_mean_range": [float(min(v["mean"] for v in per_scene.values())),
                             float(max(v["mean"] for v in per_scene.values()))],
        "bare_wall_share": float(bare.mean()),
        "bare_wall_score": float(s[bare].mean()) if bare.any() else float("nan"),
        "furnished_share": float(furnished.mean()),
        "furnished_score": {"mean": float(s[furnished].mean()), "std": float(s[furnished].std())}
        if furnished.any() else {},
        "terms": term_stats,
        "pixel_baseline": {
            "alpha": base.alpha,
            "spearman_all": spearman(pred[test], s[test]),
            "spearman_furnished": spearman(pred[ft], s[ft]),
            "n_test": int(test.sum()), "n_test_furnished": int(ft.sum()),
            "pair_accuracy_furnished_small_margin": pair_accuracy(pred, s, pairs), "n_pairs_furnished": len(pairs),
            "pair_accuracy_all_small_margin": pair_accuracy(pred, s, pairs_all), "n_pairs_all": len(pairs_all),
        },
        "records": rows,
    }
    if keep_views:
        rep["views"] = views
    return rep


__all__ = ["RaterWeights", "Rater", "Panel", "crop_view", "analyse", "ViewAnalysis", "compute_terms", "TERMS",
           "TERM_NAMES", "CATEGORY_INTEREST", "pixel_statistics", "PIXEL_STAT_NAMES", "PixelBaseline", "spearman",
           "small_margin_pairs", "pair_accuracy", "calibration_report", "sample_views", "smoothstep", "RATER_VERSION",
           "FURNISHED_SHARE", "BARE_WALL_SHARE", *TERM_NAMES, "near_share"]
