"""The rater's terms: what a view shows (:func:`analyse`) and the eleven composition terms, each a
float in [0, 1] (formulas in each function's docstring)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ...errors import InputError
from ...world.geometry import CATEGORIES, CATEGORY_ID, SUBJECT_CATEGORIES
from ...world.render import View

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
                raise InputError(f"RaterWeights.{f.name} must be a finite number >= 0, got {v!r}")
        if sum(getattr(self, t) for t in TERM_NAMES) <= 0:
            raise InputError("RaterWeights: at least one term weight must be > 0")
        if self.near_penalty > 1 or self.exposure_penalty > 1:
            raise InputError("RaterWeights: near_penalty and exposure_penalty must be <= 1")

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
        raise InputError(f"crop box must be (x1, y1, x2, y2), got {box!r}") from None
    if not (0 <= x1 < x2 <= w and 0 <= y1 < y2 <= h):
        raise InputError(f"crop box {(x1, y1, x2, y2)} is not inside the {w}x{h} view (0 <= x1 < x2 <= {w}, "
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
            raise InputError(f"the rater needs a View with rgb, depth and segmentation; {name} is missing "
                             "(render with Renderer.render(pose, depth=True, segmentation=True))")
    if view.rgb.ndim != 3 or view.rgb.shape[2] != 3:
        raise InputError(f"view.rgb must be (H, W, 3), got {view.rgb.shape}")
    for name in ("depth", "object_id", "category_id"):
        if getattr(view, name).shape != view.rgb.shape[:2]:
            raise InputError(f"view.{name} has shape {getattr(view, name).shape}, rgb {view.rgb.shape[:2]}")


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

    ``t = exp(-ln((N + 1) / 5)^2 / (2 * 0.5^2))``  (1 at N = 4; 0.19 at N = 1; 0.38 at N = 9)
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
