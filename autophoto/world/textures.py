"""Procedural textures for the generated homes.

Every texture is described by a small JSON-serialisable *recipe* (``params``) that
:func:`sample_texture_params` draws from a :class:`numpy.random.Generator`, and is rendered
by :func:`make_texture` into an ``(size, size, 3)`` ``uint8`` RGB image.  Rendering is
deterministic: all randomness inside :func:`make_texture` comes from
``numpy.random.default_rng(params["seed"])``, so a recipe stored in a scene description
reproduces the same pixels on any machine (given the same numpy version).

Texture kinds
-------------
Repeating kinds (see :data:`TILING_KINDS`) tile seamlessly in both directions: all their
noise is periodic over the tile (spectral synthesis with integer frequencies, wrapped
blurs, integer pattern repeats), so they can be repeated on floors and walls.

``wood``
    Floorboards: ``rows`` rows of planks running along x (horizontal in the image), each
    row cut by ``joints`` staggered end joints; every board has its own tone and grain
    phase, boards are separated by thin dark seams.  With ``planks=False`` it is plain,
    continuous grain for furniture surfaces.  Params: ``base`` (earlywood colour),
    ``accent`` (latewood / grain line colour), ``planks`` (bool), ``rows`` (plank rows per
    tile, 1..16), ``joints`` (end joints per row, 1..4), ``rings`` (grain lines per board
    with planks, per tile without, 1..64), ``warp`` (grain waviness in ring periods,
    0..10), ``contrast`` (0..1, strength of grain lines), ``tone_var`` (0..0.5, per-board
    brightness spread).
``fabric``
    Woven cloth: a fine plain or twill weave of ``threads`` threads per tile with per-thread
    tone jitter and low-frequency mottling; optional yarn-dyed stripes or checks.  Params:
    ``base``, ``accent`` (stripe colour), ``pattern`` ("plain" | "stripes" | "check"),
    ``weave`` ("plain" | "twill"), ``threads`` (multiple of 4, 8..128), ``stripes``
    (stripe repeats per tile, 1..16), ``stripe_width`` (fraction of a repeat, 0.05..0.9),
    ``mottle`` (0..0.3).
``tiles``
    Square ceramic tiles with grout lines, per-tile tone variation, a slight bevel and
    glaze mottling.  Params: ``base`` (tile colour), ``accent`` (grout colour), ``alt``
    (second tile colour for checkerboards), ``count`` (tiles per side, 2..8; even when
    ``checker``), ``grout`` (grout width as a fraction of the tile pitch, 0..0.2),
    ``variation`` (0..0.3, per-tile tone spread), ``checker`` (bool).
``carpet``
    Cut-pile carpet / rug: fine pile noise and mottling; ``pattern`` "plain" (wall-to-wall),
    "border" (a rug with a framed field) or "persian" (persian-ish geometric rug: borders,
    central medallion, corner spandrels and a small diamond lattice).  Params: ``base``
    (field colour), ``accent`` (border / motif colour), ``pattern``, ``pile`` (0..0.3, pile
    noise), ``mottle`` (0..0.3), ``border`` (border width as a fraction of the tile,
    0.02..0.3).  The border patterns are mirror-symmetric, so they too tile seamlessly
    (a rug geom normally shows one repeat).
``wallpaper``
    Low-contrast wallpaper: ``style`` "stripes" (regency stripes with pinstripes),
    "damask" (stylised flower motif on a centred lattice), "diamonds" (harlequin lattice of
    thin lines with dots) or "dots" (small polka dots).  Params: ``base``, ``accent``
    (motif colour), ``style``, ``repeats`` (motif repeats per tile, 1..16), ``contrast``
    (0..1, how far the motif moves from base to accent).
``concrete``
    Grey, low-contrast blotchy multi-scale noise with fine grain, tiny dark pores and a few
    light aggregate specks.  Params: ``base``, ``blotch`` (0..0.3), ``pores`` (0..1,
    pore density).
``plaster``
    Smooth painted plaster: very soft blotches plus faint diagonal trowel strokes.
    Params: ``base``, ``blotch`` (0..0.3), ``trowel`` (0..0.2).
``marble``
    Polished stone: cloudy base with turbulent primary veins along an integer direction
    and finer secondary veins.  Params: ``base``, ``accent`` (vein colour), ``veins``
    (primary vein repeats per tile, 1..8), ``direction`` ([kx, ky] small ints, vein
    orientation), ``turbulence`` (0..3), ``width`` (vein half-width as a fraction of the tile,
    0.001..0.05), ``strength``
    (0..1, vein opacity).
``metal``
    Brushed metal: fine directional streaks at two scales plus a broad sheen.  Params:
    ``base``, ``streak`` (0..0.3, streak strength), ``direction`` ("horizontal" |
    "vertical", brushing direction), ``sheen`` (0..0.3).

Non-repeating kinds:

``painting``
    Framed wall art (the frame is geometry, not part of the texture).  ``style`` chooses:
    "colorfield" (Rothko-like soft stacked rectangles on a ground; extra param ``fields``
    2..4), "geometric" (``variant`` "grid" = Mondrian-like black grid with primary fills,
    "shapes" = Bauhaus circles, half-discs, triangles and bars), "landscape" (sky gradient,
    optional sun, ``layers`` 2..6 of hills / mountains with atmospheric perspective,
    optional ``water`` with reflections; extra params ``layers``, ``sun``, ``water``) and
    "gradient" (soft multi-colour gradient with visible brush strokes; extra params
    ``angle`` in degrees and ``strokes`` 0..0.3).  Common params: ``style``, ``colors``
    (list of >= 3 RGB colours; for landscapes: sky top, sky at horizon, far hills, near
    hills, sun), ``background`` (ground / canvas colour).  A fine canvas weave is added.
``sky``
    The view out of a window: bright daylight gradient from ``zenith`` (top) to ``horizon``
    (bottom), soft clouds, optionally a hazy distant ``skyline`` ("none" | "city" |
    "trees" | "hills") of height ``skyline_height`` (fraction of the image, 0..0.4).
    ``clouds`` (0..1) is the cloud cover.  Default recipes have mean luminance > 170.
``books``
    A row of book spines for bookshelf rows: vertical bands of varied widths, colours
    and heights (dark shelf back above shorter books), rounded-spine shading and a few
    lighter title bands.  Widths always sum to the tile width, so it tiles horizontally.
    Params: ``colors`` (list of >= 2 spine colours), ``back`` (colour behind/above the
    books), ``count`` (books per tile, 3..64), ``height_var`` (0..0.6, how much shorter
    books may be), ``titles`` (0..1, fraction of books with title bands).

Palettes
--------
``sample_texture_params(kind, rng, palette)`` accepts an optional palette dict of RGB floats
in [0, 1]: ``"base"`` (main colour; for sky the zenith, for books the shelf back, for
paintings the background), ``"accent"`` (secondary colour; for sky the horizon) and
``"colors"`` (list of RGB; paintings and books).  Missing entries get tasteful per-kind
defaults (oak / walnut / birch woods, muted fabrics, white / grey / terracotta tiles, ...).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable

import cv2
import numpy as np

__all__ = ["TEXTURE_KINDS", "TILING_KINDS", "make_texture", "sample_texture_params"]

TEXTURE_KINDS: tuple[str, ...] = (
    "wood",
    "fabric",
    "tiles",
    "carpet",
    "wallpaper",
    "concrete",
    "plaster",
    "marble",
    "metal",
    "painting",
    "sky",
    "books",
)
"""All texture kinds understood by :func:`sample_texture_params` and :func:`make_texture`."""

TILING_KINDS: tuple[str, ...] = (
    "wood",
    "fabric",
    "tiles",
    "carpet",
    "wallpaper",
    "concrete",
    "plaster",
    "marble",
    "metal",
)
"""Kinds whose textures tile seamlessly in both directions (``books`` tiles along x only)."""

PAINTING_STYLES: tuple[str, ...] = ("colorfield", "geometric", "landscape", "gradient")

MIN_SIZE = 8
MAX_SIZE = 2048


# --------------------------------------------------------------------------------------
# Default colours
# --------------------------------------------------------------------------------------

_WOODS: dict[str, tuple[float, float, float]] = {
    "oak": (0.72, 0.53, 0.33),
    "walnut": (0.43, 0.28, 0.18),
    "birch": (0.88, 0.77, 0.60),
    "cherry": (0.63, 0.36, 0.22),
    "maple": (0.83, 0.65, 0.43),
    "teak": (0.60, 0.41, 0.23),
    "ash-grey": (0.68, 0.62, 0.55),
}
_FABRICS = [
    (0.56, 0.63, 0.53),  # sage
    (0.43, 0.51, 0.61),  # slate blue
    (0.80, 0.75, 0.66),  # oatmeal
    (0.32, 0.33, 0.35),  # charcoal
    (0.68, 0.43, 0.34),  # terracotta
    (0.76, 0.61, 0.31),  # mustard
    (0.73, 0.56, 0.56),  # dusty rose
    (0.22, 0.27, 0.40),  # navy
    (0.27, 0.40, 0.32),  # forest
    (0.89, 0.86, 0.79),  # cream
    (0.55, 0.50, 0.45),  # taupe
]
_TILES = [
    ((0.93, 0.93, 0.91), (0.68, 0.68, 0.66)),  # white, grey grout
    ((0.79, 0.80, 0.81), (0.90, 0.90, 0.89)),  # light grey, pale grout
    ((0.72, 0.41, 0.28), (0.80, 0.76, 0.70)),  # terracotta, sand grout
    ((0.63, 0.71, 0.64), (0.90, 0.90, 0.87)),  # sage
    ((0.24, 0.32, 0.46), (0.85, 0.85, 0.84)),  # navy
    ((0.87, 0.81, 0.71), (0.70, 0.66, 0.60)),  # beige
    ((0.29, 0.30, 0.32), (0.62, 0.62, 0.62)),  # charcoal
    ((0.64, 0.77, 0.85), (0.93, 0.93, 0.92)),  # pale blue
]
_CARPETS = [
    ((0.52, 0.17, 0.19), (0.86, 0.76, 0.58)),  # burgundy / cream
    ((0.20, 0.26, 0.40), (0.82, 0.70, 0.45)),  # navy / gold
    ((0.78, 0.73, 0.64), (0.45, 0.38, 0.32)),  # beige / brown
    ((0.52, 0.53, 0.54), (0.82, 0.82, 0.80)),  # grey / pale grey
    ((0.88, 0.85, 0.78), (0.40, 0.45, 0.52)),  # cream / slate
    ((0.28, 0.40, 0.33), (0.85, 0.78, 0.62)),  # forest / sand
    ((0.66, 0.36, 0.24), (0.25, 0.28, 0.36)),  # rust / ink
]
_WALLPAPERS = [
    (0.92, 0.89, 0.81),  # cream
    (0.79, 0.84, 0.77),  # pale sage
    (0.74, 0.80, 0.86),  # dusty blue
    (0.91, 0.82, 0.80),  # blush
    (0.85, 0.85, 0.84),  # pale grey
    (0.95, 0.93, 0.89),  # warm white
    (0.93, 0.88, 0.70),  # soft yellow
    (0.60, 0.67, 0.62),  # muted green
]
_CONCRETES = [(0.62, 0.62, 0.61), (0.70, 0.69, 0.67), (0.55, 0.56, 0.57), (0.66, 0.64, 0.60)]
_PLASTERS = [
    (0.93, 0.91, 0.87),
    (0.89, 0.86, 0.80),
    (0.94, 0.93, 0.91),
    (0.91, 0.85, 0.81),
    (0.87, 0.84, 0.76),
    (0.84, 0.86, 0.84),
]
_MARBLES = [
    ((0.93, 0.93, 0.92), (0.47, 0.49, 0.52)),  # carrara
    ((0.95, 0.93, 0.89), (0.62, 0.53, 0.42)),  # calacatta
    ((0.11, 0.11, 0.12), (0.84, 0.84, 0.82)),  # nero marquina
    ((0.16, 0.29, 0.23), (0.78, 0.84, 0.78)),  # verde
    ((0.58, 0.59, 0.61), (0.92, 0.92, 0.91)),  # grey
    ((0.90, 0.84, 0.78), (0.62, 0.45, 0.38)),  # rosa
]
_METALS = [
    (0.72, 0.73, 0.75),  # steel
    (0.81, 0.82, 0.83),  # aluminium
    (0.78, 0.64, 0.37),  # brass
    (0.73, 0.46, 0.33),  # copper
    (0.23, 0.23, 0.25),  # black steel
    (0.86, 0.87, 0.88),  # chrome
]
_BOOK_COLORS = [
    (0.52, 0.13, 0.14),  # oxblood
    (0.17, 0.23, 0.40),  # navy
    (0.18, 0.34, 0.25),  # bottle green
    (0.78, 0.60, 0.25),  # ochre
    (0.88, 0.84, 0.74),  # cream
    (0.12, 0.12, 0.13),  # black
    (0.42, 0.27, 0.17),  # brown
    (0.18, 0.45, 0.47),  # teal
    (0.75, 0.62, 0.48),  # tan
    (0.55, 0.56, 0.58),  # grey
    (0.80, 0.38, 0.20),  # orange
    (0.65, 0.22, 0.25),  # red
    (0.36, 0.30, 0.45),  # purple
]
_ART_PALETTES = [
    [(0.15, 0.27, 0.33), (0.16, 0.62, 0.56), (0.91, 0.77, 0.42), (0.96, 0.64, 0.38), (0.91, 0.44, 0.32)],
    [(0.80, 0.24, 0.20), (0.95, 0.78, 0.30), (0.12, 0.32, 0.60), (0.93, 0.91, 0.85), (0.10, 0.10, 0.10)],
    [(0.55, 0.16, 0.20), (0.85, 0.42, 0.25), (0.96, 0.84, 0.62), (0.42, 0.13, 0.16), (0.25, 0.10, 0.12)],
    [(0.13, 0.20, 0.35), (0.31, 0.46, 0.62), (0.66, 0.78, 0.84), (0.92, 0.88, 0.80), (0.85, 0.55, 0.38)],
    [(0.36, 0.45, 0.35), (0.62, 0.68, 0.52), (0.88, 0.84, 0.70), (0.80, 0.60, 0.42), (0.48, 0.33, 0.27)],
    [(0.93, 0.55, 0.56), (0.98, 0.82, 0.72), (0.45, 0.64, 0.70), (0.20, 0.33, 0.42), (0.97, 0.93, 0.87)],
    [(0.08, 0.10, 0.14), (0.85, 0.30, 0.12), (0.95, 0.67, 0.20), (0.91, 0.88, 0.82), (0.30, 0.43, 0.50)],
    [(0.42, 0.24, 0.45), (0.75, 0.40, 0.55), (0.96, 0.70, 0.55), (0.98, 0.90, 0.70), (0.25, 0.15, 0.30)],
]
_LANDSCAPE_PALETTES = [
    # sky top, sky horizon, far hills, near hills, sun
    [(0.36, 0.58, 0.84), (0.82, 0.89, 0.94), (0.55, 0.65, 0.78), (0.20, 0.35, 0.22), (1.00, 0.97, 0.86)],
    [(0.30, 0.32, 0.55), (0.98, 0.66, 0.45), (0.55, 0.40, 0.55), (0.18, 0.14, 0.25), (1.00, 0.86, 0.55)],
    [(0.62, 0.70, 0.76), (0.90, 0.90, 0.86), (0.66, 0.72, 0.74), (0.30, 0.38, 0.40), (0.98, 0.96, 0.90)],
    [(0.20, 0.42, 0.70), (0.95, 0.85, 0.65), (0.62, 0.55, 0.60), (0.45, 0.32, 0.20), (1.00, 0.92, 0.70)],
    [(0.45, 0.62, 0.80), (0.92, 0.92, 0.86), (0.52, 0.62, 0.58), (0.36, 0.46, 0.22), (1.00, 1.00, 0.92)],
]
_MONDRIAN = [
    (0.82, 0.15, 0.12),
    (0.10, 0.25, 0.58),
    (0.96, 0.82, 0.17),
    (0.93, 0.92, 0.88),
    (0.08, 0.08, 0.09),
]

# --------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------


def _kinds_hint() -> str:
    return "valid kinds: " + ", ".join(TEXTURE_KINDS)


def _canon(obj):
    """Canonical JSON-able copy: floats rounded to 4 decimals, numpy scalars to Python."""
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, numbers.Integral):
        return int(obj)
    if isinstance(obj, numbers.Real):
        return round(float(obj), 4)
    if isinstance(obj, str):
        return obj
    if isinstance(obj, dict):
        return {str(k): _canon(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | np.ndarray):
        return [_canon(v) for v in obj]
    raise TypeError(f"cannot canonicalise {type(obj).__name__}")


def _clip01(c) -> np.ndarray:
    return np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)


def _jitter(rng: np.random.Generator, c, amount: float) -> list[float]:
    """Colour ``c`` with a small brightness and per-channel jitter."""
    c = np.asarray(c, dtype=np.float64)
    c = c * (1.0 + rng.normal(0.0, amount)) + rng.normal(0.0, amount * 0.35, 3)
    return [float(v) for v in _clip01(c)]


def _mix(a, b, t: float) -> list[float]:
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return [float(v) for v in _clip01(a + (b - a) * t)]


def _shade(c, f: float) -> list[float]:
    return [float(v) for v in _clip01(np.asarray(c, dtype=np.float64) * f)]


def _lum(c) -> float:
    c = np.asarray(c, dtype=np.float64)
    return float(0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2])


def _smooth(e0: float, e1: float, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _grid(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre coordinates in tile units: x of shape (1, S), y of shape (S, 1)."""
    t = (np.arange(size, dtype=np.float64) + 0.5) / size
    return t[None, :], t[:, None]


def _line_dist(t: np.ndarray, n: float) -> np.ndarray:
    """Distance (tile units) from ``t`` to the nearest of the lines ``k / n``."""
    f = t * n
    return np.abs(f - np.round(f)) / n


def _spectral(
    rng: np.random.Generator,
    size: int,
    kx_max: int,
    ky_max: int,
    amp: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> np.ndarray:
    """Periodic noise with unit std from random Fourier coefficients of integer frequency.

    ``amp(kx, ky)`` gives the amplitude for frequency (kx, ky) in cycles per tile.  The
    coefficients drawn depend only on (kx_max, ky_max), not on ``size``, so the same
    recipe gives the same large-scale pattern at every resolution.
    """
    kx_max = max(1, int(kx_max))
    ky_max = max(1, int(ky_max))
    c = rng.standard_normal((2, 2 * ky_max + 1, kx_max + 1))
    ky = np.arange(-ky_max, ky_max + 1, dtype=np.float64)[:, None]
    kx = np.arange(0, kx_max + 1, dtype=np.float64)[None, :]
    a = amp(kx, ky) * np.ones((2 * ky_max + 1, kx_max + 1))
    a[ky_max, 0] = 0.0  # no DC
    coef = (c[0] + 1j * c[1]) * a
    h = size // 2 - 1
    tx, ty = min(kx_max, h), min(ky_max, h)
    spec = np.zeros((size, size // 2 + 1), dtype=np.complex128)
    spec[np.arange(-ty, ty + 1) % size, : tx + 1] = coef[ky_max - ty : ky_max + ty + 1, : tx + 1]
    out = np.fft.irfft2(spec, s=(size, size))
    s = out.std()
    return out / s if s > 1e-12 else out


def _blob(rng: np.random.Generator, size: int, fx: float, fy: float | None = None) -> np.ndarray:
    """Smooth periodic noise with Gaussian spectrum: features about 1/f of the tile."""
    fy = fx if fy is None else fy
    return _spectral(
        rng,
        size,
        math.ceil(3 * fx) + 1,
        math.ceil(3 * fy) + 1,
        lambda kx, ky: np.exp(-0.5 * ((kx / fx) ** 2 + (ky / fy) ** 2)),
    )


def _fbm(rng: np.random.Generator, size: int, beta: float, kmax: int, kmin: float = 1.0) -> np.ndarray:
    """Periodic fractal (1/f^beta amplitude) noise with frequencies kmin..kmax cycles per tile."""

    def amp(kx, ky):
        r = np.sqrt(kx * kx + ky * ky)
        return np.where((r >= kmin) & (r <= kmax), np.maximum(r, 1.0) ** (-beta), 0.0)

    return _spectral(rng, size, kmax, kmax, amp)


def _oriented(
    rng: np.random.Generator, size: int, f_along: float, f_across: float, angle: float
) -> np.ndarray:
    """Periodic noise stretched along direction ``angle`` (radians): streaks/strokes."""
    ca, sa = math.cos(angle), math.sin(angle)
    k = math.ceil(3 * max(f_along, f_across)) + 1

    def amp(kx, ky):
        # frequency component along the streak direction should be small
        along = kx * ca + ky * sa
        across = -kx * sa + ky * ca
        return np.exp(-0.5 * ((along / f_along) ** 2 + (across / f_across) ** 2))

    return _spectral(rng, size, k, k, amp)


def _level_dist_px(periodic: np.ndarray, kx: float, ky: float) -> np.ndarray:
    """Pixel distance to the nearest integer level of ``t = kx*x + ky*y + periodic``.

    Uses |t - round(t)| / |grad t| so lines keep a constant pixel width however the
    warp stretches them (no broken, aliased veins).
    """
    S = periodic.shape[0]
    x, y = _grid(S)
    t = kx * x + ky * y + periodic
    gx = (np.roll(periodic, -1, axis=1) - np.roll(periodic, 1, axis=1)) * 0.5 + kx / S
    gy = (np.roll(periodic, -1, axis=0) - np.roll(periodic, 1, axis=0)) * 0.5 + ky / S
    g = np.sqrt(gx * gx + gy * gy) + 1e-6
    return np.abs(t - np.round(t)) / g


def _wrap_blur(img: np.ndarray, sigma_px: float) -> np.ndarray:
    """Gaussian blur with periodic (wrap-around) borders."""
    if sigma_px <= 0:
        return img
    pad = int(math.ceil(3 * sigma_px)) + 1
    widths = ((pad, pad), (pad, pad)) + ((0, 0),) * (img.ndim - 2)
    p = np.pad(img.astype(np.float32), widths, mode="wrap")
    b = cv2.GaussianBlur(p, (0, 0), sigma_px)
    return b[pad:-pad, pad:-pad].astype(np.float64)


def _lerp(a, b, t) -> np.ndarray:
    """Blend colour(s) ``a`` -> ``b`` by weight map ``t`` (H, W) -> (H, W, 3)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    return a + (b - a) * t[..., None]


def _to_uint8(img: np.ndarray) -> np.ndarray:
    return np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)


# --------------------------------------------------------------------------------------
# Parameter access with validation
# --------------------------------------------------------------------------------------


class _P:
    """Validated read access to a recipe."""

    def __init__(self, kind: str, params: dict):
        self.kind = kind
        self.p = params

    def _err(self, key: str, what: str) -> ValueError:
        return ValueError(
            f"texture {self.kind!r}: param {key!r} {what} (got {self.p.get(key)!r}); {_kinds_hint()}"
        )

    def int(self, key: str, lo: int, hi: int) -> int:
        v = self.p[key]
        if (
            isinstance(v, bool)
            or not isinstance(v, numbers.Real)
            or not math.isfinite(float(v))
            or float(v) != int(v)
        ):
            raise self._err(key, "must be an int")
        v = int(v)
        if not lo <= v <= hi:
            raise self._err(key, f"must be in [{lo}, {hi}]")
        return v

    def float(self, key: str, lo: float, hi: float) -> float:
        v = self.p[key]
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(float(v)):
            raise self._err(key, "must be a finite number")
        v = float(v)
        if not lo <= v <= hi:
            raise self._err(key, f"must be in [{lo}, {hi}]")
        return v

    def bool(self, key: str) -> bool:
        v = self.p[key]
        if not isinstance(v, bool | np.bool_):
            raise self._err(key, "must be a bool")
        return bool(v)

    def choice(self, key: str, options: tuple[str, ...]) -> str:
        v = self.p[key]
        if v not in options:
            raise self._err(key, f"must be one of {options}")
        return str(v)

    def color(self, key: str) -> np.ndarray:
        return _as_color(self.p[key], f"texture {self.kind!r}: param {key!r}")

    def colors(self, key: str, min_n: int) -> np.ndarray:
        v = self.p[key]
        if not isinstance(v, list | tuple) or len(v) < min_n:
            raise self._err(key, f"must be a list of at least {min_n} RGB colours")
        return np.stack([_as_color(c, f"texture {self.kind!r}: param {key!r}") for c in v])


def _as_color(v, where: str) -> np.ndarray:
    try:
        c = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        c = None
    if c is None or c.shape != (3,) or not np.all(np.isfinite(c)) or c.min() < 0 or c.max() > 1:
        raise ValueError(f"{where}: colour must be 3 floats in [0, 1] (got {v!r}); {_kinds_hint()}")
    return c


# --------------------------------------------------------------------------------------
# Samplers (recipe drawing)
# --------------------------------------------------------------------------------------


def _palette(palette: dict | None, kind: str) -> tuple[list | None, list | None, list | None]:
    if palette is None:
        return None, None, None
    if not isinstance(palette, dict):
        raise ValueError(f"palette for {kind!r} must be a dict or None (got {type(palette).__name__})")
    where = f"palette for {kind!r}"
    base = _as_color(palette["base"], where + " 'base'").tolist() if palette.get("base") is not None else None
    acc = (
        _as_color(palette["accent"], where + " 'accent'").tolist()
        if palette.get("accent") is not None
        else None
    )
    cols = None
    if palette.get("colors") is not None:
        raw = palette["colors"]
        if not isinstance(raw, list | tuple) or len(raw) == 0:
            raise ValueError(f"{where} 'colors' must be a non-empty list of RGB colours")
        cols = [_as_color(c, where + " 'colors'").tolist() for c in raw]
    return base, acc, cols


def _pick(rng: np.random.Generator, seq):
    return seq[int(rng.integers(len(seq)))]


def _sample_wood(rng, base, acc, cols):
    if base is None:
        base = _jitter(rng, _pick(rng, list(_WOODS.values())), 0.04)
    if acc is None:
        b = np.asarray(base)
        acc = _clip01(b * 0.62 * np.array([1.0, 0.93, 0.85])).tolist()
    planks = bool(rng.random() < 0.6)
    return {
        "base": base,
        "accent": acc,
        "planks": planks,
        "rows": int(rng.integers(4, 8)),
        "joints": int(rng.integers(1, 3)),
        "rings": int(rng.integers(3, 7)) if planks else int(rng.integers(7, 15)),
        "warp": float(rng.uniform(0.4, 1.2)) if planks else float(rng.uniform(0.6, 1.5)),
        "contrast": float(rng.uniform(0.35, 0.6)),
        "tone_var": float(rng.uniform(0.04, 0.1)),
    }


def _sample_fabric(rng, base, acc, cols):
    if base is None:
        base = _jitter(rng, _pick(rng, _FABRICS), 0.03)
    if acc is None:
        if rng.random() < 0.5:
            acc = _jitter(rng, _pick(rng, _FABRICS), 0.03)
        else:
            acc = _shade(base, 0.55) if _lum(base) > 0.45 else _mix(base, (1, 1, 1), 0.55)
    pattern = str(_pick(rng, ("plain", "plain", "stripes", "check")))
    return {
        "base": base,
        "accent": acc,
        "pattern": pattern,
        "weave": str(_pick(rng, ("plain", "twill"))),
        "threads": int(rng.integers(10, 17)) * 4,
        "stripes": int(rng.integers(2, 7)),
        "stripe_width": float(rng.uniform(0.15, 0.5)),
        "mottle": float(rng.uniform(0.02, 0.05)),
    }


def _sample_tiles(rng, base, acc, cols):
    t_base, t_grout = _pick(rng, _TILES)
    if base is None:
        base = _jitter(rng, t_base, 0.02)
    if acc is None:
        acc = _jitter(rng, t_grout, 0.02) if base is not None else list(t_grout)
        if abs(_lum(acc) - _lum(base)) < 0.08:
            acc = _shade(base, 0.7) if _lum(base) > 0.5 else _mix(base, (1, 1, 1), 0.6)
    checker = bool(rng.random() < 0.2)
    alt = _shade(base, 0.25) if _lum(base) > 0.5 else _mix(base, (0.95, 0.95, 0.93), 0.85)
    count = int(rng.integers(1, 5)) * 2 if checker else int(rng.integers(2, 9))
    return {
        "base": base,
        "accent": acc,
        "alt": alt,
        "count": count,
        "grout": float(rng.uniform(0.02, 0.05)),
        "variation": float(rng.uniform(0.02, 0.06)),
        "checker": checker,
    }


def _sample_carpet(rng, base, acc, cols):
    c_base, c_acc = _pick(rng, _CARPETS)
    if base is None:
        base = _jitter(rng, c_base, 0.03)
    if acc is None:
        acc = _jitter(rng, c_acc, 0.03)
    return {
        "base": base,
        "accent": acc,
        "pattern": str(_pick(rng, ("plain", "border", "persian"))),
        "pile": float(rng.uniform(0.05, 0.09)),
        "mottle": float(rng.uniform(0.03, 0.08)),
        "border": float(rng.uniform(0.07, 0.13)),
    }


def _sample_wallpaper(rng, base, acc, cols):
    if base is None:
        base = _jitter(rng, _pick(rng, _WALLPAPERS), 0.02)
    if acc is None:
        if rng.random() < 0.6:
            acc = _shade(base, 0.72) if _lum(base) > 0.5 else _mix(base, (1, 1, 1), 0.4)
        else:
            acc = _mix(base, _pick(rng, ((0.85, 0.75, 0.5), (1, 1, 1), (0.45, 0.5, 0.45))), 0.6)
        if abs(_lum(acc) - _lum(base)) < 0.12:
            acc = _shade(base, 0.72)
    style = str(_pick(rng, ("stripes", "damask", "diamonds", "dots")))
    repeats = {"stripes": (3, 7), "damask": (3, 6), "diamonds": (3, 7), "dots": (5, 11)}[style]
    return {
        "base": base,
        "accent": acc,
        "style": style,
        "repeats": int(rng.integers(*repeats)),
        "contrast": float(rng.uniform(0.35, 0.6)),
    }


def _sample_concrete(rng, base, acc, cols):
    if base is None:
        base = _jitter(rng, _pick(rng, _CONCRETES), 0.03)
    return {"base": base, "blotch": float(rng.uniform(0.04, 0.09)), "pores": float(rng.uniform(0.2, 0.7))}


def _sample_plaster(rng, base, acc, cols):
    if base is None:
        base = _jitter(rng, _pick(rng, _PLASTERS), 0.015)
    return {"base": base, "blotch": float(rng.uniform(0.015, 0.04)), "trowel": float(rng.uniform(0.01, 0.03))}


def _sample_marble(rng, base, acc, cols):
    m_base, m_acc = _pick(rng, _MARBLES)
    if base is None:
        base = _jitter(rng, m_base, 0.01)
    if acc is None:
        acc = _jitter(rng, m_acc, 0.02) if base is not None else list(m_acc)
    direction = _pick(rng, ([1, 1], [1, -1], [2, 1], [1, 2], [2, -1], [1, 0], [0, 1]))
    return {
        "base": base,
        "accent": acc,
        "veins": int(rng.integers(1, 3)),
        "direction": list(direction),
        "turbulence": float(rng.uniform(0.35, 0.8)),
        "width": float(rng.uniform(0.004, 0.01)),
        "strength": float(rng.uniform(0.55, 0.85)),
    }


def _sample_metal(rng, base, acc, cols):
    if base is None:
        base = _jitter(rng, _pick(rng, _METALS), 0.02)
    return {
        "base": base,
        "streak": float(rng.uniform(0.03, 0.07)),
        "direction": str(_pick(rng, ("horizontal", "vertical"))),
        "sheen": float(rng.uniform(0.03, 0.07)),
    }


def _sample_books(rng, base, acc, cols):
    if cols is None:
        if base is not None:
            b = np.asarray(base)
            cols = [_jitter(rng, b * f, 0.04) for f in (0.6, 0.8, 1.0, 1.15)]
            if acc is not None:
                cols.append(list(acc))
        else:
            idx = rng.choice(len(_BOOK_COLORS), size=int(rng.integers(5, 9)), replace=False)
            cols = [_jitter(rng, _BOOK_COLORS[i], 0.03) for i in idx]
    if len(cols) == 1:
        cols = [cols[0], _shade(cols[0], 0.75)]
    back = base if base is not None else _jitter(rng, (0.10, 0.08, 0.07), 0.1)
    return {
        "colors": cols,
        "back": back,
        "count": int(rng.integers(9, 18)),
        "height_var": float(rng.uniform(0.12, 0.3)),
        "titles": float(rng.uniform(0.35, 0.8)),
    }


def _sample_painting(rng, base, acc, cols):
    style = str(_pick(rng, PAINTING_STYLES))
    p: dict = {"style": style}
    if style == "landscape":
        pal = [list(c) for c in _pick(rng, _LANDSCAPE_PALETTES)]
        pal = [_jitter(rng, c, 0.03) for c in pal]
        p["layers"] = int(rng.integers(3, 6))
        p["sun"] = bool(rng.random() < 0.6)
        p["water"] = bool(rng.random() < 0.35)
    elif style == "geometric":
        p["variant"] = str(_pick(rng, ("grid", "shapes")))
        if p["variant"] == "grid" and rng.random() < 0.6:
            pal = [list(c) for c in _MONDRIAN]
        else:
            pal = [_jitter(rng, c, 0.02) for c in _pick(rng, _ART_PALETTES)]
    else:
        pal = [_jitter(rng, c, 0.03) for c in _pick(rng, _ART_PALETTES)]
        if style == "colorfield":
            p["fields"] = int(rng.integers(2, 4))
        else:
            p["angle"] = float(rng.uniform(0, 180))
            p["strokes"] = float(rng.uniform(0.03, 0.06))
    order = rng.permutation(len(pal)).tolist()
    if style != "landscape":  # landscape colours have fixed roles
        pal = [pal[i] for i in order]
    if cols is not None:
        pal = list(cols)
        if acc is not None:
            pal.append(acc)
        while len(pal) < 3:
            pal.append(_shade(pal[-1], 0.6) if _lum(pal[-1]) > 0.5 else _mix(pal[-1], (1, 1, 1), 0.5))
    elif base is not None or acc is not None:
        given = [c for c in (base, acc) if c is not None]
        pal = given + pal[: max(3, 5 - len(given))]
    if base is not None:
        bg = base
    elif style == "geometric" and p.get("variant") == "grid":
        bg = [0.93, 0.92, 0.88]
    elif style == "geometric":
        bg = _pick(rng, ([0.93, 0.90, 0.83], [0.90, 0.88, 0.84], [0.15, 0.16, 0.18], pal[-1]))
    elif style == "colorfield":
        bg = _shade(pal[-1], 0.7)
    else:
        bg = [0.93, 0.91, 0.86]
    p["colors"] = pal
    p["background"] = bg
    return p


def _sample_sky(rng, base, acc, cols):
    zen = base if base is not None else _jitter(rng, (0.42, 0.63, 0.90), 0.04)
    hor = acc if acc is not None else _jitter(rng, (0.84, 0.90, 0.97), 0.015)
    skyline = str(_pick(rng, ("none", "city", "trees", "hills")))
    return {
        "zenith": zen,
        "horizon": hor,
        "clouds": float(rng.uniform(0.15, 0.6)),
        "skyline": skyline,
        "skyline_height": float(rng.uniform(0.08, 0.22)) if skyline != "none" else 0.0,
    }


_SAMPLERS = {
    "wood": _sample_wood,
    "fabric": _sample_fabric,
    "tiles": _sample_tiles,
    "carpet": _sample_carpet,
    "wallpaper": _sample_wallpaper,
    "concrete": _sample_concrete,
    "plaster": _sample_plaster,
    "marble": _sample_marble,
    "metal": _sample_metal,
    "painting": _sample_painting,
    "sky": _sample_sky,
    "books": _sample_books,
}


def sample_texture_params(kind: str, rng: np.random.Generator, palette: dict | None = None) -> dict:
    """Draw a texture recipe for ``kind`` from ``rng``.

    Args:
        kind: one of :data:`TEXTURE_KINDS`.
        rng: the generator to draw from (the only source of randomness).
        palette: optional colours as RGB floats in [0, 1]: ``"base"``, ``"accent"`` and
            (paintings, books) ``"colors"``; see the module docstring for what each kind
            does with them.  Missing entries get per-kind defaults.

    Returns:
        A canonical, JSON-serialisable dict (str / int / bool / lists / floats rounded to
        4 decimals) with a ``"seed"`` int in [0, 2**31 - 1] plus the kind's params, ready
        for :func:`make_texture`.  A JSON round trip returns an equal dict.
    """
    if kind not in _SAMPLERS:
        raise ValueError(f"unknown texture kind {kind!r}; {_kinds_hint()}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator (got {type(rng).__name__})")
    base, acc, cols = _palette(palette, kind)
    seed = int(rng.integers(0, 2**31))
    params = _SAMPLERS[kind](rng, base, acc, cols)
    return _canon({"seed": seed, **params})


# --------------------------------------------------------------------------------------
# Renderers
# --------------------------------------------------------------------------------------


def _render_wood(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    base, acc = q.color("base"), q.color("accent")
    planks = q.bool("planks")
    rows, joints = q.int("rows", 1, 16), q.int("joints", 1, 4)
    rings = q.int("rings", 1, 64)
    warp, contrast = q.float("warp", 0.0, 10.0), q.float("contrast", 0.0, 1.0)
    tone_var = q.float("tone_var", 0.0, 0.5)
    x, y = _grid(S)
    px = S / 128.0
    xi = np.arange(S)
    if planks:
        yr = y * rows + 0.5  # the tile edge runs through the middle of a plank row
        row = np.floor(yr).astype(np.int64) % rows  # (S, 1)
        # evenly spread, jittered end joints; every row gets its own offset (staggered)
        jit = (rng.random((rows, joints)) - 0.5) * (0.5 / joints)
        jpos = np.sort((rng.random((rows, 1)) + np.arange(joints)[None, :] / joints + jit) % 1.0, axis=1)
        jrow = jpos[row[:, 0]][:, None, :]  # (S, 1, J)
        cnt = (x[:, :, None] >= jrow).sum(-1)  # (S, S)
        board = row * joints + cnt % joints
        nb = rows * joints
        dx = np.abs(x[:, :, None] - jrow)
        dx = np.minimum(dx, 1.0 - dx).min(-1) * S  # px to the nearest end joint
        dy = np.broadcast_to(_line_dist(yr, 1.0) / rows * S, (S, S))
        d = np.minimum(dx, dy)
        hw = 0.35 * max(px, 1.0)
        seam = np.clip(hw + 0.5 - d, 0.0, 1.0)
        bevel = np.exp(-d / (1.5 * max(px, 1.0)))
        kb = np.maximum(1, np.round(rows * rings * rng.uniform(0.8, 1.2, nb))).astype(np.int64)
    else:
        board = np.zeros((S, S), dtype=np.int64)
        nb = 1
        seam = bevel = np.zeros((S, S))
        kb = np.array([rings], dtype=np.int64)

    phase = rng.random(nb)
    tone = 1.0 + np.clip(rng.normal(0.0, tone_var, nb), -2.5 * tone_var, 2.5 * tone_var)
    tint = rng.normal(0.0, 0.06 * tone_var, (nb, 3)) * base[None, :]
    shift = (rng.random(nb) * S).astype(np.int64)
    n_warp = _blob(rng, S, 1.0 if planks else 0.8, 3.0 if planks else 2.5)
    n_fib = _blob(rng, S, 2.5, 36.0)
    n_mott = _blob(rng, S, 3.0, 6.0)
    cols = (xi[None, :] + shift[board]) % S  # each board sees a different stretch of noise
    rows_i = np.broadcast_to(xi[:, None], (S, S))
    w = n_warp[rows_i, cols]
    fib = n_fib[rows_i, cols]
    t = kb[board] * y + phase[board] + warp * w + 0.06 * fib
    f = t - np.floor(t)
    late = _smooth(0.45, 0.96, f) * (1.0 - _smooth(0.96, 1.0, f))
    g = np.clip(contrast * (0.75 * late + 0.35 * (0.5 + 0.3 * fib)), 0.0, 1.0)
    board_col = base[None, :] * tone[:, None] + tint
    bc = board_col[board]
    img = bc + (acc[None, None, :] - bc) * g[..., None]
    img = img * (1.0 + 0.035 * n_mott)[..., None]
    img = img * (1.0 - 0.1 * bevel - 0.45 * seam)[..., None]
    return img


def _render_fabric(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    base, acc = q.color("base"), q.color("accent")
    pattern = q.choice("pattern", ("plain", "stripes", "check"))
    weave = q.choice("weave", ("plain", "twill"))
    n = q.int("threads", 8, 128)
    if n % 4:
        raise q._err("threads", "must be a multiple of 4")
    stripes = q.int("stripes", 1, 16)
    sw = q.float("stripe_width", 0.05, 0.9)
    mottle = q.float("mottle", 0.0, 0.3)
    x, y = _grid(S)
    u, v = x * n, y * n
    i = np.floor(u).astype(np.int64) % n  # warp thread index (1, S)
    j = np.floor(v).astype(np.int64) % n  # weft thread index (S, 1)
    fu, fv = u - np.floor(u), v - np.floor(v)
    over = ((i + j) % 2 == 0) if weave == "plain" else ((i + j) % 4 < 2)
    # thread cross-section profiles (rounded yarns) and a dip where the yarn dives under
    prof_u = np.sqrt(np.sin(np.pi * fu))
    prof_v = np.sqrt(np.sin(np.pi * fv))
    warp_b = 0.78 + 0.22 * prof_u * (0.75 + 0.25 * prof_v)
    weft_b = 0.74 + 0.22 * prof_v * (0.75 + 0.25 * prof_u)
    bright = np.where(over, warp_b, weft_b)
    warp_tone = 1.0 + rng.normal(0.0, 0.035, n)
    weft_tone = 1.0 + rng.normal(0.0, 0.035, n)
    tone = np.where(over, warp_tone[i], weft_tone[j])

    def stripe(idx):
        return (((idx + 0.5) * stripes / n) % 1.0) < sw

    warp_is_acc = stripe(i) if pattern in ("stripes", "check") else np.zeros_like(i, dtype=bool)
    weft_is_acc = stripe(j) if pattern == "check" else np.zeros_like(j, dtype=bool)
    is_acc = np.where(over, warp_is_acc, weft_is_acc)
    col = np.where(is_acc[..., None], acc, base)
    mott = _blob(rng, S, 3.0)
    fuzz = _wrap_blur(rng.standard_normal((S, S)), 0.5)
    shade = bright * tone * (1.0 + 0.6 * mottle * mott + 0.03 * fuzz)
    img = col * shade[..., None]
    img = _wrap_blur(img, 0.35 * S / 128.0)
    return img / 0.93  # keep the mean near the base colour


def _render_tiles(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    base, grout_c, alt = q.color("base"), q.color("accent"), q.color("alt")
    n = q.int("count", 2, 8)
    g = q.float("grout", 0.0, 0.2)
    var = q.float("variation", 0.0, 0.3)
    checker = q.bool("checker")
    if checker and n % 2:
        raise q._err("count", "must be even for a checkerboard to tile")
    x, y = _grid(S)
    i = np.floor(x * n).astype(np.int64) % n
    j = np.floor(y * n).astype(np.int64) % n
    dx = _line_dist(x, n) * S
    dy = _line_dist(y, n) * S
    d = np.minimum(dx, dy)  # px to the nearest grout line
    hw = max(0.5 * g * S / n, 0.45)
    grout = np.clip(hw + 0.5 - d, 0.0, 1.0)
    tone = 1.0 + rng.normal(0.0, var, (n, n))
    tint = rng.normal(0.0, 0.1 * var, (n, n, 3)) * base
    tile_col = np.where(((i + j) % 2 == 1)[..., None] & checker, alt, base)
    tile_col = tile_col * tone[j, i][..., None] + tint[j, i]
    glaze = _blob(rng, S, 2.0 * n)
    # soft bevel: darker next to the grout, faint highlight on the upper-left of each tile
    fu = (x * n) % 1.0
    fv = (y * n) % 1.0
    edge = np.exp(-np.maximum(d - hw, 0.0) / max(1.2, 0.04 * S / n))
    light = 0.03 * (0.5 - 0.5 * (fu + fv))
    img = tile_col * (1.0 + 0.02 * glaze - 0.1 * edge + light)[..., None]
    gnoise = _wrap_blur(rng.standard_normal((S, S)), 0.7)
    gcol = grout_c[None, None, :] * (1.0 + 0.05 * gnoise)[..., None]
    return img + (gcol - img) * grout[..., None]


def _render_carpet(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    base, acc = q.color("base"), q.color("accent")
    pattern = q.choice("pattern", ("plain", "border", "persian"))
    pile = q.float("pile", 0.0, 0.3)
    mottle = q.float("mottle", 0.0, 0.3)
    bw = q.float("border", 0.02, 0.3)
    x, y = _grid(S)
    aa = 0.7 / S
    mid = np.asarray(base) * 0.55 + np.asarray(acc) * 0.45
    dark = np.asarray(base) * 0.55
    img = np.broadcast_to(base, (S, S, 3)).astype(np.float64)

    def band(dist, lo, hi):
        return _smooth(lo - aa, lo + aa, dist) * (1.0 - _smooth(hi - aa, hi + aa, dist))

    if pattern != "plain":
        de = np.minimum(np.minimum(x, 1 - x), np.minimum(y, 1 - y))  # distance to the tile edge
        outer = 1.0 - _smooth(bw - aa, bw + aa, de)  # whole border zone
        if pattern == "border":
            img = _lerp(img, acc, outer)
            img = _lerp(img, mid, band(de, bw * 0.35, bw * 0.5))
            img = _lerp(img, acc, band(de, bw * 1.35, bw * 1.5))
        else:
            # border zone: accent band with a repeating lozenge chain and guard stripes
            img = _lerp(img, dark, outer)
            along = np.where(np.minimum(x, 1 - x) < np.minimum(y, 1 - y), y, x)
            m = max(2, round(1.0 / (bw * 1.6)))
            cu = np.abs((along * m) % 1.0 - 0.5) * 2  # 0 at motif centre
            cv = np.abs(de / bw - 0.5) * 2
            loz = (cu + cv) < 0.75
            img = _lerp(img, acc, outer * _smooth(0.8, 0.7, cu + cv))
            img = _lerp(img, base, outer * _smooth(0.35, 0.25, cu + cv) * loz)
            img = _lerp(img, acc, band(de, bw, bw * 1.12))
            img = _lerp(img, mid, band(de, bw * 1.25, bw * 1.32))
            # field: diamond lattice of small motifs
            fld = _smooth(bw * 1.32, bw * 1.32 + aa, de)
            k = 8
            a = (x + y) * k
            b = (x - y) * k
            la = np.abs(a - np.round(a))
            lb = np.abs(b - np.round(b))
            lattice = np.maximum(_smooth(0.06, 0.02, la), _smooth(0.06, 0.02, lb))
            img = _lerp(img, mid, fld * lattice * 0.8)
            cx, cy = np.abs(x - 0.5), np.abs(y - 0.5)
            # central medallion: stepped diamond with a core
            r = cx + cy
            img = _lerp(img, acc, fld * _smooth(0.25 + aa, 0.25 - aa, r))
            img = _lerp(img, dark, fld * _smooth(0.20 + aa, 0.20 - aa, r))
            img = _lerp(img, mid, fld * _smooth(0.12 + aa, 0.12 - aa, r))
            img = _lerp(img, acc, fld * _smooth(0.05 + aa, 0.05 - aa, np.maximum(cx, cy)))
            # corner spandrels
            rc = (0.5 - cx) + (0.5 - cy)
            img = _lerp(img, acc, fld * _smooth(0.36 + aa, 0.36 - aa, rc))
            img = _lerp(img, dark, fld * _smooth(0.3 + aa, 0.3 - aa, rc))
    img = _wrap_blur(img, 0.5 * S / 128.0)
    fine = _wrap_blur(rng.standard_normal((S, S)), 0.55 * S / 128.0)
    fine /= fine.std() + 1e-9
    mott = _blob(rng, S, 4.0)
    tuft = _blob(rng, S, 20.0)
    shade = 1.0 + pile * fine + mottle * mott + 0.4 * pile * tuft
    return img * shade[..., None]


def _render_wallpaper(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    base, acc = q.color("base"), q.color("accent")
    style = q.choice("style", ("stripes", "damask", "diamonds", "dots"))
    n = q.int("repeats", 1, 16)
    contrast = q.float("contrast", 0.0, 1.0)
    x, y = _grid(S)
    aa = 0.8 / S  # antialiasing width in tile units
    if style == "stripes":
        f = (x * n) % 1.0
        wide = _smooth(0.0, aa * n, f) * _smooth(0.42 + aa * n, 0.42, f)
        pin = np.abs(f - 0.71) < 0.018 + 0.5 * aa * n
        m = np.broadcast_to(np.maximum(0.8 * wide, pin * 1.0), (S, S))
    else:
        # centred rectangular lattice (points at cell corners and centres): any n tiles
        u, v = x * n, y * n
        du1, dv1 = u - np.round(u), v - np.round(v)
        du2, dv2 = u - np.floor(u) - 0.5, v - np.floor(v) - 0.5
        first = (np.abs(du1) + np.abs(dv1)) < (np.abs(du2) + np.abs(dv2))
        du = np.where(first, du1, du2)
        dv = np.where(first, dv1, dv2)
        e = aa * n
        if style == "dots":
            r = np.sqrt(du * du + dv * dv)
            m = _smooth(0.1 + e, 0.1 - e, r)
        elif style == "diamonds":
            a = (x + y) * n
            b = (x - y) * n
            la = np.abs(a - np.round(a))
            lb = np.abs(b - np.round(b))
            lines = np.maximum(_smooth(0.03 + e, 0.03 - e, la), _smooth(0.03 + e, 0.03 - e, lb))
            r = np.sqrt(du * du + dv * dv)
            dots = _smooth(0.06 + e, 0.06 - e, r) * (~first)
            m = np.maximum(0.7 * lines, dots)
        else:  # damask-like flower motif: petals + core + a lozenge frame on the other lattice
            r = np.sqrt(du * du + (dv * 0.85) ** 2)
            th = np.arctan2(dv, du)
            petal_r = 0.2 * (0.55 + 0.45 * np.abs(np.cos(2 * th))) + 0.05 * np.cos(8 * th)
            petals = _smooth(petal_r + e, petal_r - e, r) * first
            core = _smooth(0.045 + e, 0.045 - e, r)
            ring = _smooth(0.015 + e, 0.0, np.abs(r - 0.3)) * first
            lr = np.abs(du) + np.abs(dv)
            loz = _smooth(0.12 + e, 0.12 - e, lr) * (~first) * (1 - _smooth(0.06 + e, 0.06 - e, lr))
            m = np.clip(np.maximum.reduce([petals * (1 - core), ring * 0.6, loz * 0.8]), 0, 1)
    img = _lerp(base, acc, contrast * m)
    paper = _blob(rng, S, 5.0)
    fine = _wrap_blur(rng.standard_normal((S, S)), 0.6)
    return img * (1.0 + 0.007 * paper + 0.008 * fine)[..., None]


def _render_concrete(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    base = q.color("base")
    blotch = q.float("blotch", 0.0, 0.3)
    pores = q.float("pores", 0.0, 1.0)
    big = _fbm(rng, S, 1.6, 24)
    mid = _blob(rng, S, 14.0)
    fine = _wrap_blur(rng.standard_normal((S, S)), 0.6)
    fine /= fine.std() + 1e-9
    n_pores = int(pores * 0.004 * 128 * 128)  # per tile, independent of size
    pts = rng.random((n_pores, 2))
    rad = rng.uniform(0.4, 1.0, n_pores)
    n_spk = int(0.002 * 128 * 128)
    spk = rng.random((n_spk, 2))
    px = S / 128.0
    pm = np.zeros((S, S), dtype=np.float32)
    idx = (pts * S).astype(np.int64) % S
    np.add.at(pm, (idx[:, 1], idx[:, 0]), (rad * px * 2.0) ** 2)
    pm = _wrap_blur(pm, 0.6 * px)
    sm = np.zeros((S, S), dtype=np.float32)
    sidx = (spk * S).astype(np.int64) % S
    np.add.at(sm, (sidx[:, 1], sidx[:, 0]), 1.0)
    sm = _wrap_blur(sm, 0.5 * px)
    pm = np.clip(pm / (pm.max() + 1e-9) * 1.6, 0, 1) if n_pores else pm
    sm = np.clip(sm / (sm.max() + 1e-9), 0, 1) if n_spk else sm
    shade = 1.0 + blotch * big + 0.35 * blotch * mid + 0.035 * fine - 0.35 * pm + 0.06 * sm
    gray = np.full(3, float(np.mean(base)))
    # blotches drift slightly toward neutral grey so the tint is not perfectly flat
    drift = _lerp(base, gray, 0.15 + 0.15 * np.clip(big * 0.5, -1, 1))
    return drift * shade[..., None]


def _render_plaster(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    base = q.color("base")
    blotch = q.float("blotch", 0.0, 0.3)
    trowel = q.float("trowel", 0.0, 0.2)
    big = _fbm(rng, S, 2.0, 16)
    ang = rng.uniform(0, math.pi)
    s1 = _oriented(rng, S, 1.5, 7.0, ang)
    s2 = _oriented(rng, S, 1.5, 7.0, ang + rng.uniform(0.9, 2.2))
    strokes = np.abs(s1) * 0.6 + np.abs(s2) * 0.4
    strokes = strokes - strokes.mean()
    fine = _wrap_blur(rng.standard_normal((S, S)), 0.7)
    fine /= fine.std() + 1e-9
    shade = 1.0 + blotch * big + trowel * strokes + 0.008 * fine
    return base * shade[..., None]


def _render_marble(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    base, acc = q.color("base"), q.color("accent")
    nv = q.int("veins", 1, 8)
    dirn = q.p["direction"]
    if (
        not isinstance(dirn, list | tuple)
        or len(dirn) != 2
        or not all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in dirn)
        or not any(dirn)
        or max(abs(int(v)) for v in dirn) > 4
    ):
        raise q._err("direction", "must be [kx, ky] with small ints (|k| <= 4), not both 0")
    kx, ky = int(dirn[0]), int(dirn[1])
    turb = q.float("turbulence", 0.0, 3.0)
    width = q.float("width", 0.001, 0.05)
    strength = q.float("strength", 0.0, 1.0)
    x, y = _grid(S)
    warp1 = _fbm(rng, S, 2.0, 8)  # large, smooth meanders
    warp2 = _fbm(rng, S, 1.3, 40)  # fine wiggle
    warp3 = _fbm(rng, S, 2.2, 10)
    cloud = _fbm(rng, S, 1.8, 20)
    thick = _blob(rng, S, 2.0)
    w_px = max(width * S, 0.6)
    thick_m = np.clip(0.35 + 0.65 * (0.5 + 0.5 * thick), 0.15, 1.3)
    d1 = _level_dist_px(turb * (0.5 * warp1 + 0.05 * warp2), nv * kx, nv * ky)
    vein = np.exp(-((d1 / (w_px * thick_m)) ** 2))
    # a soft stained halo around the main veins
    vein = np.maximum(vein, 0.3 * np.exp(-((d1 / (w_px * 6.0)) ** 2)) * (0.5 + 0.5 * thick))
    # secondary, thinner veins in the perpendicular integer direction
    d2 = _level_dist_px(turb * (0.8 * warp3 + 0.08 * warp2), (nv + 1) * ky, -(nv + 1) * kx)
    vein2 = 0.45 * np.exp(-((d2 / max(0.5 * w_px, 0.7)) ** 2)) * np.clip(0.8 * thick, 0, 1)
    m = np.clip(strength * np.maximum(vein, vein2), 0, 1)
    img = _lerp(base, acc, m)
    lum_dir = 1.0 if _lum(base) > _lum(acc) else -1.0
    return img * (1.0 + 0.04 * lum_dir * cloud)[..., None]


def _render_metal(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    base = q.color("base")
    streak = q.float("streak", 0.0, 0.3)
    direction = q.choice("direction", ("horizontal", "vertical"))
    sheen = q.float("sheen", 0.0, 0.3)
    fine = _spectral(
        rng,
        S,
        3,
        96,
        lambda kx, ky: (
            np.exp(-0.5 * (kx / 1.2) ** 2) * (np.abs(ky) >= 8) * np.maximum(np.abs(ky), 1.0) ** -0.3
        ),
    )
    coarse = _blob(rng, S, 1.0, 14.0)
    broad = _blob(rng, S, 1.0, 2.0)
    scratch = _spectral(rng, S, 2, 60, lambda kx, ky: np.exp(-0.5 * (kx / 0.8) ** 2) * (np.abs(ky) > 20))
    scratch = np.clip(scratch - 2.2, 0, None)
    shade = 1.0 + streak * (0.7 * fine + 0.5 * coarse) + sheen * broad + 0.5 * streak * scratch
    if direction == "vertical":
        shade = shade.T
    return base * shade[..., None]


def _render_books(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    cols = q.colors("colors", 2)
    back = q.color("back")
    n = q.int("count", 3, 64)
    hv = q.float("height_var", 0.0, 0.6)
    titles = q.float("titles", 0.0, 1.0)
    wts = rng.uniform(0.55, 1.6, n)
    edges = np.round(np.concatenate([[0.0], np.cumsum(wts) / wts.sum()]) * S).astype(np.int64)
    edges[-1] = S
    xs = np.arange(S)
    book = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, n - 1)  # (S,)
    left, right = edges[book], edges[book + 1]
    width = np.maximum(right - left, 1)
    u = (xs + 0.5 - left) / width  # 0..1 across each spine
    ci = rng.integers(0, len(cols), n)
    # avoid the same colour on neighbours where possible
    for k in range(1, n):
        if ci[k] == ci[k - 1] and len(cols) > 1:
            ci[k] = (ci[k] + 1 + rng.integers(0, len(cols) - 1)) % len(cols)
    if n > 1 and ci[-1] == ci[0] and len(cols) > 2:
        ci[-1] = next(c for c in range(len(cols)) if c not in (ci[0], ci[-2]))
    bcol = cols[ci] * (1.0 + rng.normal(0.0, 0.07, (n, 1)))
    top = 0.03 + hv * rng.random(n)  # distance of the book top from the image top
    has_title = rng.random(n) < titles
    t_pos = rng.uniform(0.12, 0.3, n)
    t_h = rng.uniform(0.04, 0.09, n)
    t_two = rng.random(n) < 0.5
    label = rng.random(n) < 0.2
    t_col = np.where(rng.random(n)[:, None] < 0.6, np.array([0.85, 0.72, 0.42]), np.array([0.9, 0.88, 0.82]))
    x, y = _grid(S)
    b = book[None, :]
    spine_top = top[b]
    h = 1.0 - spine_top
    rel = (y - spine_top) / h  # 0 at the top of each book, 1 at the shelf
    inside = y >= spine_top
    img = np.broadcast_to(bcol[b], (S, S, 3)).astype(np.float64)
    # title bands: light bands near the top of the spine (optionally a second one lower down)
    aa = 1.0 / S
    band1 = _smooth(t_pos[b] - aa, t_pos[b], rel) * _smooth(t_pos[b] + t_h[b] + aa, t_pos[b] + t_h[b], rel)
    p2 = 1.0 - t_pos[b] * 0.6
    band2 = _smooth(p2 - aa, p2, rel) * _smooth(p2 + 0.6 * t_h[b] + aa, p2 + 0.6 * t_h[b], rel)
    lab_y = 0.45
    lab = (np.abs(rel - lab_y) < 0.12) & (np.abs(u[None, :] - 0.5) < 0.3)
    tm = (band1 + band2 * t_two[b]) * has_title[b] + lab * label[b] * 0.9
    tcol = np.where(label[b][..., None] & lab[..., None], np.array([0.88, 0.84, 0.74]), t_col[b])
    img = img + (tcol - img) * (np.clip(tm, 0, 1) * 0.85)[..., None]
    # rounded spine shading, dark gaps between books, faint cloth/leather grain
    roll = 0.7 + 0.3 * np.sqrt(np.clip(np.sin(np.pi * u), 0, 1))
    gap = np.clip(1.2 - np.minimum(u * width, (1.0 - u) * width) * 1.2 * (128.0 / S), 0, 1) * 0.5
    grain = _spectral(rng, S, 4, 40, lambda kx, ky: np.exp(-0.5 * (ky / 2.0) ** 2) * (np.abs(kx) > 3))
    shade = (roll * (1.0 - gap))[None, :] * (1.0 + 0.03 * grain)
    shade = shade * (1.0 - 0.25 * _smooth(0.85, 1.0, y))  # shelf shadow at the bottom
    img = img * shade[..., None]
    # the shelf back above shorter books, with a soft shadow under the shelf above
    bk = back * (0.75 + 0.25 * _smooth(0.0, 0.3, y))
    top_edge = _smooth(spine_top - aa, spine_top + aa, y)
    out = bk[..., None, :] * np.ones((1, S, 1)) + (img - bk[..., None, :]) * (top_edge * inside)[..., None]
    return out


def _render_painting(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    style = q.choice("style", PAINTING_STYLES)
    cols = q.colors("colors", 3)
    bg = q.color("background")
    x, y = _grid(S)
    X = np.broadcast_to(x, (S, S))
    Y = np.broadcast_to(y, (S, S))
    aa = 0.8 / S
    if style == "colorfield":
        nf = q.int("fields", 2, 4)
        brush = _oriented(rng, S, 2.0, 10.0, 0.0)
        brush2 = _oriented(rng, S, 3.0, 12.0, math.pi / 2 + rng.normal(0, 0.2))
        img = bg * (1.0 + 0.025 * brush + 0.012 * brush2)[..., None]
        mx = rng.uniform(0.08, 0.12)
        my = rng.uniform(0.06, 0.09)
        gapf = rng.uniform(0.04, 0.07)
        hs = rng.uniform(0.6, 1.6, nf)
        hs = hs / hs.sum() * (1.0 - 2 * my - gapf * (nf - 1))
        edge_n = _blob(rng, S, 10.0)
        fi = rng.permutation(len(cols))
        y0 = my
        for k in range(nf):
            c = cols[fi[k % len(cols)]]
            if np.abs(c - bg).sum() < 0.15:
                c = np.clip(c * 1.3 + 0.05, 0, 1)
            cy = y0 + hs[k] / 2
            d = np.maximum(np.abs(X - 0.5) - (0.5 - mx), np.abs(Y - cy) - hs[k] / 2)
            d = d + 0.006 * edge_n
            m = 1.0 - _smooth(-0.045, 0.015, d)
            glow = 1.0 + 0.05 * (1.0 - _smooth(0.0, 0.5, np.abs(Y - cy) / hs[k]))
            fc = c * (glow * (1.0 + 0.025 * brush + 0.015 * brush2))[..., None]
            img = img + (fc - img) * (m * 0.94)[..., None]
            y0 += hs[k] + gapf
    elif style == "geometric":
        variant = q.choice("variant", ("grid", "shapes"))
        img = np.broadcast_to(bg, (S, S, 3)).astype(np.float64)
        if variant == "grid":
            rects = [(0.0, 0.0, 1.0, 1.0)]
            lines = []
            for _ in range(int(rng.integers(5, 9))):
                areas = np.array([(r[2] - r[0]) * (r[3] - r[1]) for r in rects])
                k = int(rng.choice(len(rects), p=areas / areas.sum()))
                x0, y0, x1, y1 = rects.pop(k)
                vert = (x1 - x0) > (y1 - y0) if rng.random() < 0.7 else rng.random() < 0.5
                t = rng.uniform(0.3, 0.7)
                if vert:
                    s = x0 + (x1 - x0) * t
                    rects += [(x0, y0, s, y1), (s, y0, x1, y1)]
                    lines.append((s, y0, s, y1))
                else:
                    s = y0 + (y1 - y0) * t
                    rects += [(x0, y0, x1, s), (x0, s, x1, y1)]
                    lines.append((x0, s, x1, s))
            fills = [c for c in cols if _lum(c) > 0.15 and np.abs(c - bg).sum() > 0.2]
            if not fills:
                fills = list(cols)
            order = rng.permutation(len(rects))
            nfill = min(len(rects), int(rng.integers(2, 5)))
            ink = min(cols, key=_lum)
            if _lum(ink) > 0.25:
                ink = np.array([0.08, 0.08, 0.09])
            for idx_f, k in enumerate(order[:nfill]):
                x0, y0, x1, y1 = rects[k]
                m = (X >= x0) & (X < x1) & (Y >= y0) & (Y < y1)
                img = np.where(m[..., None], fills[idx_f % len(fills)], img)
            lw = 0.012 + 0.008 * rng.random()
            for x0, y0, x1, y1 in lines:
                m = (X >= x0 - lw) & (X <= x1 + lw) & (Y >= y0 - lw) & (Y <= y1 + lw)
                img = np.where(m[..., None], ink, img)
        else:
            shapes = int(rng.integers(4, 8))
            last = -1
            for _ in range(shapes):
                ci = int(rng.integers(len(cols)))
                if ci == last or np.abs(cols[ci] - bg).sum() < 0.2:
                    ci = (ci + 1) % len(cols)
                last = ci
                c = cols[ci]
                kind = rng.choice(["circle", "half", "tri", "bar", "ring"], p=[0.3, 0.2, 0.2, 0.2, 0.1])
                cx, cy = rng.uniform(0.2, 0.8, 2)
                r = rng.uniform(0.1, 0.3)
                if kind in ("circle", "ring", "half"):
                    d = np.sqrt((X - cx) ** 2 + (Y - cy) ** 2) - r
                    if kind == "ring":
                        d = np.abs(d + r * 0.25) - r * 0.18
                    if kind == "half":
                        a = rng.uniform(0, 2 * math.pi)
                        d = np.maximum(d, (X - cx) * math.cos(a) + (Y - cy) * math.sin(a))
                elif kind == "tri":
                    a0 = rng.uniform(0, 2 * math.pi)
                    d = np.full((S, S), -np.inf)
                    for e in range(3):
                        a = a0 + e * 2 * math.pi / 3
                        d = np.maximum(d, (X - cx) * math.cos(a) + (Y - cy) * math.sin(a) - r * 0.55)
                else:
                    a = rng.choice([0.0, math.pi / 2, math.pi / 4, -math.pi / 4])
                    ca, sa = math.cos(a), math.sin(a)
                    lx = (X - cx) * ca + (Y - cy) * sa
                    ly = -(X - cx) * sa + (Y - cy) * ca
                    d = np.maximum(np.abs(lx) - r * 1.2, np.abs(ly) - r * 0.18)
                m = np.clip(0.5 - d / aa, 0, 1)
                img = img + (c - img) * m[..., None]
    elif style == "landscape":
        nl = q.int("layers", 2, 6)
        sun = q.bool("sun")
        water = q.bool("water")
        sky_top, sky_hor = cols[0], cols[1]
        far = cols[2]
        near = cols[3] if len(cols) > 3 else cols[2] * 0.5
        sun_c = cols[4] if len(cols) > 4 else np.array([1.0, 0.97, 0.88])
        horizon = rng.uniform(0.5, 0.62)
        wy = rng.uniform(0.74, 0.84) if water else 2.0
        img = _lerp(sky_top, sky_hor, np.clip(Y / horizon, 0, 1) ** 1.3)
        sx, sy = rng.uniform(0.2, 0.8), rng.uniform(0.15, horizon - 0.12)
        if sun:
            r = np.sqrt((X - sx) ** 2 + (Y - sy) ** 2)
            img = img + (sun_c - img) * (0.5 * np.exp(-r / 0.12))[..., None]
            img = img + (sun_c - img) * np.clip((0.055 - r) / aa + 0.5, 0, 1)[..., None]
        clouds = _oriented(rng, S, 1.5, 6.0, 0.0)
        cl = _smooth(0.9, 2.2, clouds) * (Y < horizon)
        img = img + (np.array([1.0, 0.99, 0.97]) - img) * (0.5 * cl)[..., None]
        xs = x[0]
        lowest = min(wy, 1.0) - 0.04
        for k in range(nl):
            dk = k / max(nl - 1, 1)  # 0 = farthest
            kk = np.arange(1, 14)
            amps = kk ** -(1.4 + 0.5 * dk) * rng.normal(0, 1, kk.size)
            ph = rng.uniform(0, 2 * math.pi, kk.size)
            prof = (amps[:, None] * np.sin(2 * math.pi * kk[:, None] * xs[None, :] + ph[:, None])).sum(0)
            prof /= np.abs(prof).max() + 1e-9
            base_y = horizon - 0.12 * (1 - dk) + (lowest - horizon) * dk * 0.8
            amp = 0.12 * (1 - dk) + 0.05
            ridge = base_y - amp * prof
            c = _mix(_mix(far, sky_hor, 0.35 * (1 - dk)), near, dk)
            c = np.asarray(c)
            m = np.clip((Y - ridge[None, :]) * S + 0.5, 0, 1)
            depth = np.clip((Y - ridge[None, :]) / 0.25, 0, 1)
            lc = c * (1.0 - 0.12 * depth)[..., None]
            img = img + (lc - img) * m[..., None]
        if water:
            refl = _lerp(sky_hor, sky_top, np.clip((Y - wy) / (1 - wy), 0, 1) ** 0.8) * 0.92
            rip = _oriented(rng, S, 1.0, 30.0, 0.0)
            refl = refl * (1.0 + 0.06 * rip)[..., None]
            if sun:
                glint = np.exp(-np.abs(X - sx) / 0.05) * _smooth(0.6, 1.8, rip)
                refl = refl + (sun_c - refl) * (0.6 * glint * (Y > wy))[..., None]
            m = np.clip((Y - wy) * S + 0.5, 0, 1)
            img = img + (refl - img) * m[..., None]
        brush = _oriented(rng, S, 2.0, 16.0, 0.15)
        img = img * (1.0 + 0.015 * brush)[..., None]
        img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.6 * S / 128.0).astype(np.float64)
    else:  # gradient
        ang = math.radians(q.float("angle", -360.0, 360.0))
        strokes = q.float("strokes", 0.0, 0.3)
        warp = _blob(rng, S, 1.5)
        t = (X - 0.5) * math.cos(ang) + (Y - 0.5) * math.sin(ang)
        t = np.clip((t / (abs(math.cos(ang)) * 0.5 + abs(math.sin(ang)) * 0.5 + 1e-9) + 1) / 2, 0, 1)
        t = np.clip(t + 0.08 * warp, 0, 1)
        nc = min(len(cols), 3 + int(rng.integers(0, 2)))
        pick = [cols[i] for i in rng.permutation(len(cols))[:nc]]
        pos = t * (nc - 1)
        i0 = np.clip(np.floor(pos).astype(np.int64), 0, nc - 2)
        fr = _smooth(0.0, 1.0, pos - i0)
        stack = np.stack(pick)
        img = stack[i0] + (stack[i0 + 1] - stack[i0]) * fr[..., None]
        s_ang = ang + math.pi / 2 + rng.normal(0, 0.3)
        st1 = _oriented(rng, S, 1.2, 8.0, s_ang)
        st2 = _oriented(rng, S, 2.5, 22.0, s_ang + rng.normal(0, 0.4))
        img = img * (1.0 + strokes * (0.6 * st1 + 0.35 * st2))[..., None]
        dab = _smooth(1.6, 2.8, st1)
        img = img + (np.asarray(pick[-1]) - img) * (0.2 * dab)[..., None]
    canvas = (np.sin(2 * math.pi * x * 64) * np.sin(2 * math.pi * y * 64)) * 0.012
    grain = rng.standard_normal((S, S)) * 0.01
    return img * (1.0 + canvas + grain)[..., None]


def _render_sky(q: _P, S: int, rng: np.random.Generator) -> np.ndarray:
    zen, hor = q.color("zenith"), q.color("horizon")
    cover = q.float("clouds", 0.0, 1.0)
    skyline = q.choice("skyline", ("none", "city", "trees", "hills"))
    sh = q.float("skyline_height", 0.0, 0.4)
    x, y = _grid(S)
    X = np.broadcast_to(x, (S, S))
    Y = np.broadcast_to(y, (S, S))
    img = _lerp(zen, hor, np.broadcast_to(np.clip(y, 0, 1) ** 0.9, (S, S)))
    # sun glow from an off-screen sun above
    gx = rng.uniform(-0.2, 1.2)
    r = np.sqrt((X - gx) ** 2 + (Y + 0.3) ** 2)
    img = img + (1.0 - img) * (0.25 * np.exp(-r / 0.45))[..., None]
    n1 = _spectral(
        rng,
        S,
        12,
        12,
        lambda kx, ky: (((2.2 * kx) ** 2 + ky * ky + 1.0) ** -0.95) * (kx * kx + ky * ky <= 144),
    )
    thr = 1.6 - 2.2 * cover
    c = _smooth(thr, thr + 1.1, n1)
    c = c * (1.0 - 0.5 * _smooth(0.55, 1.0, Y))
    under = np.clip(np.roll(n1, -max(1, S // 40), axis=0) - n1, 0, None)
    cloud_col = np.array([1.0, 1.0, 1.0]) * (1.0 - 0.12 * np.clip(under * 2.0, 0, 1))[..., None]
    cloud_col = cloud_col * np.array([0.99, 0.99, 1.0])
    img = img + (cloud_col - img) * (0.92 * c)[..., None]
    if skyline != "none" and sh > 0:
        xs = x[0]
        if skyline == "city":
            nb = int(rng.integers(14, 28))
            w = rng.uniform(0.5, 1.5, nb)
            edges = np.concatenate([[0], np.cumsum(w) / w.sum()])
            hts = sh * rng.uniform(0.35, 1.0, nb)
            bi = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, nb - 1)
            prof = hts[bi]
            col = np.asarray(_mix(hor, (0.48, 0.53, 0.6), 0.45))
        elif skyline == "trees":
            kk = np.arange(1, 40)
            amps = kk**-0.9 * rng.normal(0, 1, kk.size)
            ph = rng.uniform(0, 2 * math.pi, kk.size)
            prof = (amps[:, None] * np.sin(2 * math.pi * kk[:, None] * xs[None, :] + ph[:, None])).sum(0)
            prof = sh * (0.7 + 0.3 * prof / (np.abs(prof).max() + 1e-9))
            col = np.asarray(_mix(hor, (0.32, 0.45, 0.36), 0.5))
        else:
            kk = np.arange(1, 6)
            amps = kk**-1.5 * rng.normal(0, 1, kk.size)
            ph = rng.uniform(0, 2 * math.pi, kk.size)
            prof = (amps[:, None] * np.sin(2 * math.pi * kk[:, None] * xs[None, :] + ph[:, None])).sum(0)
            prof = sh * (0.65 + 0.35 * prof / (np.abs(prof).max() + 1e-9))
            col = np.asarray(_mix(hor, (0.45, 0.58, 0.52), 0.4))
        ridge = 1.0 - prof
        m = np.clip((Y - ridge[None, :]) * S + 0.5, 0, 1)
        haze = 1.0 - 0.08 * _smooth(0.0, 1.0, (Y - ridge[None, :]) / np.maximum(prof[None, :], 1e-3))
        img = img + (col * haze[..., None] - img) * m[..., None]
    return img


_RENDERERS = {
    "wood": _render_wood,
    "fabric": _render_fabric,
    "tiles": _render_tiles,
    "carpet": _render_carpet,
    "wallpaper": _render_wallpaper,
    "concrete": _render_concrete,
    "plaster": _render_plaster,
    "marble": _render_marble,
    "metal": _render_metal,
    "painting": _render_painting,
    "sky": _render_sky,
    "books": _render_books,
}

_REQUIRED: dict[str, tuple[str, ...]] = {
    "wood": ("base", "accent", "planks", "rows", "joints", "rings", "warp", "contrast", "tone_var"),
    "fabric": ("base", "accent", "pattern", "weave", "threads", "stripes", "stripe_width", "mottle"),
    "tiles": ("base", "accent", "alt", "count", "grout", "variation", "checker"),
    "carpet": ("base", "accent", "pattern", "pile", "mottle", "border"),
    "wallpaper": ("base", "accent", "style", "repeats", "contrast"),
    "concrete": ("base", "blotch", "pores"),
    "plaster": ("base", "blotch", "trowel"),
    "marble": ("base", "accent", "veins", "direction", "turbulence", "width", "strength"),
    "metal": ("base", "streak", "direction", "sheen"),
    "painting": ("style", "colors", "background"),
    "sky": ("zenith", "horizon", "clouds", "skyline", "skyline_height"),
    "books": ("colors", "back", "count", "height_var", "titles"),
}
_PAINTING_EXTRA: dict[str, tuple[str, ...]] = {
    "colorfield": ("fields",),
    "geometric": ("variant",),
    "landscape": ("layers", "sun", "water"),
    "gradient": ("angle", "strokes"),
}


def make_texture(kind: str, params: dict, size: int = 128) -> np.ndarray:
    """Render the recipe ``params`` (from :func:`sample_texture_params`) as an RGB image.

    Args:
        kind: one of :data:`TEXTURE_KINDS`.
        params: the recipe; must contain ``"seed"`` and the kind's params (see the module
            docstring).  Extra keys are ignored.
        size: edge length in pixels, an int in [8, 2048].

    Returns:
        ``uint8`` array of shape ``(size, size, 3)`` in RGB order.  Deterministic: the same
        (kind, params, size) always gives the same array.  Kinds in :data:`TILING_KINDS`
        tile seamlessly; ``books`` tiles along x.

    Raises:
        ValueError: unknown kind, bad size, missing or invalid params.
    """
    if kind not in _RENDERERS:
        raise ValueError(f"unknown texture kind {kind!r}; {_kinds_hint()}")
    if isinstance(size, bool) or not isinstance(size, numbers.Integral):
        raise ValueError(
            f"texture size must be an int in [{MIN_SIZE}, {MAX_SIZE}] (got {size!r}); {_kinds_hint()}"
        )
    size = int(size)
    if not MIN_SIZE <= size <= MAX_SIZE:
        raise ValueError(f"texture size must be in [{MIN_SIZE}, {MAX_SIZE}] (got {size}); {_kinds_hint()}")
    if not isinstance(params, dict):
        raise ValueError(f"params for {kind!r} must be a dict (got {type(params).__name__}); {_kinds_hint()}")
    required = ("seed",) + _REQUIRED[kind]
    if kind == "painting" and params.get("style") in _PAINTING_EXTRA:
        required = required + _PAINTING_EXTRA[params["style"]]
    missing = [k for k in required if k not in params]
    if missing:
        raise ValueError(
            f"params for texture {kind!r} missing required key(s) {missing}; "
            f"{kind!r} needs {list(required)}; {_kinds_hint()}"
        )
    seed = params["seed"]
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= int(seed) < 2**63:
        raise ValueError(
            f"params 'seed' for {kind!r} must be a non-negative int (got {seed!r}); {_kinds_hint()}"
        )
    rng = np.random.default_rng(int(seed))
    img = _RENDERERS[kind](_P(kind, params), size, rng)
    return _to_uint8(np.asarray(img, dtype=np.float64))
