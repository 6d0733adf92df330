"""Shared parts of the procedural textures: the kinds' names, the default palettes, noise and
colour helpers, and validated access to a recipe (:class:`Params`)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable

import cv2
import numpy as np

from ...errors import InputError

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
    "brick",
    "painting",
    "sky",
    "books",
)
"""All texture kinds understood by :func:`sample_texture_params` and :func:`make_texture`."""


PAINTING_STYLES: tuple[str, ...] = ("colorfield", "geometric", "landscape", "gradient")


MIN_SIZE = 8


MAX_SIZE = 2048


WOODS: dict[str, tuple[float, float, float]] = {
    "oak": (0.72, 0.53, 0.33),
    "walnut": (0.43, 0.28, 0.18),
    "birch": (0.88, 0.77, 0.60),
    "cherry": (0.63, 0.36, 0.22),
    "maple": (0.83, 0.65, 0.43),
    "teak": (0.60, 0.41, 0.23),
    "ash-grey": (0.68, 0.62, 0.55),
}


FABRICS = [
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


TILES = [
    ((0.93, 0.93, 0.91), (0.68, 0.68, 0.66)),  # white, grey grout
    ((0.79, 0.80, 0.81), (0.90, 0.90, 0.89)),  # light grey, pale grout
    ((0.72, 0.41, 0.28), (0.80, 0.76, 0.70)),  # terracotta, sand grout
    ((0.63, 0.71, 0.64), (0.90, 0.90, 0.87)),  # sage
    ((0.24, 0.32, 0.46), (0.85, 0.85, 0.84)),  # navy
    ((0.87, 0.81, 0.71), (0.70, 0.66, 0.60)),  # beige
    ((0.29, 0.30, 0.32), (0.62, 0.62, 0.62)),  # charcoal
    ((0.64, 0.77, 0.85), (0.93, 0.93, 0.92)),  # pale blue
]


CARPETS = [
    ((0.52, 0.17, 0.19), (0.86, 0.76, 0.58)),  # burgundy / cream
    ((0.20, 0.26, 0.40), (0.82, 0.70, 0.45)),  # navy / gold
    ((0.78, 0.73, 0.64), (0.45, 0.38, 0.32)),  # beige / brown
    ((0.52, 0.53, 0.54), (0.82, 0.82, 0.80)),  # grey / pale grey
    ((0.88, 0.85, 0.78), (0.40, 0.45, 0.52)),  # cream / slate
    ((0.28, 0.40, 0.33), (0.85, 0.78, 0.62)),  # forest / sand
    ((0.66, 0.36, 0.24), (0.25, 0.28, 0.36)),  # rust / ink
]


WALLPAPERS = [
    (0.92, 0.89, 0.81),  # cream
    (0.79, 0.84, 0.77),  # pale sage
    (0.74, 0.80, 0.86),  # dusty blue
    (0.91, 0.82, 0.80),  # blush
    (0.85, 0.85, 0.84),  # pale grey
    (0.95, 0.93, 0.89),  # warm white
    (0.93, 0.88, 0.70),  # soft yellow
    (0.60, 0.67, 0.62),  # muted green
]


BRICKS = [  # (brick, mortar): painted white, painted grey, raw red, dark clinker
    ((0.90, 0.89, 0.86), (0.80, 0.79, 0.76)),
    ((0.52, 0.53, 0.54), (0.44, 0.45, 0.46)),
    ((0.58, 0.31, 0.22), (0.72, 0.70, 0.66)),
    ((0.26, 0.22, 0.21), (0.36, 0.35, 0.34)),
]


CONCRETES = [(0.62, 0.62, 0.61), (0.70, 0.69, 0.67), (0.55, 0.56, 0.57), (0.66, 0.64, 0.60)]


PLASTERS = [
    (0.93, 0.91, 0.87),
    (0.89, 0.86, 0.80),
    (0.94, 0.93, 0.91),
    (0.91, 0.85, 0.81),
    (0.87, 0.84, 0.76),
    (0.84, 0.86, 0.84),
]


MARBLES = [
    ((0.93, 0.93, 0.92), (0.47, 0.49, 0.52)),  # carrara
    ((0.95, 0.93, 0.89), (0.62, 0.53, 0.42)),  # calacatta
    ((0.11, 0.11, 0.12), (0.84, 0.84, 0.82)),  # nero marquina
    ((0.16, 0.29, 0.23), (0.78, 0.84, 0.78)),  # verde
    ((0.58, 0.59, 0.61), (0.92, 0.92, 0.91)),  # grey
    ((0.90, 0.84, 0.78), (0.62, 0.45, 0.38)),  # rosa
]


METALS = [
    (0.72, 0.73, 0.75),  # steel
    (0.81, 0.82, 0.83),  # aluminium
    (0.78, 0.64, 0.37),  # brass
    (0.73, 0.46, 0.33),  # copper
    (0.23, 0.23, 0.25),  # black steel
    (0.86, 0.87, 0.88),  # chrome
]


BOOK_COLORS = [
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


ART_PALETTES = [
    [(0.15, 0.27, 0.33), (0.16, 0.62, 0.56), (0.91, 0.77, 0.42), (0.96, 0.64, 0.38), (0.91, 0.44, 0.32)],
    [(0.80, 0.24, 0.20), (0.95, 0.78, 0.30), (0.12, 0.32, 0.60), (0.93, 0.91, 0.85), (0.10, 0.10, 0.10)],
    [(0.55, 0.16, 0.20), (0.85, 0.42, 0.25), (0.96, 0.84, 0.62), (0.42, 0.13, 0.16), (0.25, 0.10, 0.12)],
    [(0.13, 0.20, 0.35), (0.31, 0.46, 0.62), (0.66, 0.78, 0.84), (0.92, 0.88, 0.80), (0.85, 0.55, 0.38)],
    [(0.36, 0.45, 0.35), (0.62, 0.68, 0.52), (0.88, 0.84, 0.70), (0.80, 0.60, 0.42), (0.48, 0.33, 0.27)],
    [(0.93, 0.55, 0.56), (0.98, 0.82, 0.72), (0.45, 0.64, 0.70), (0.20, 0.33, 0.42), (0.97, 0.93, 0.87)],
    [(0.08, 0.10, 0.14), (0.85, 0.30, 0.12), (0.95, 0.67, 0.20), (0.91, 0.88, 0.82), (0.30, 0.43, 0.50)],
    [(0.42, 0.24, 0.45), (0.75, 0.40, 0.55), (0.96, 0.70, 0.55), (0.98, 0.90, 0.70), (0.25, 0.15, 0.30)],
]


LANDSCAPE_PALETTES = [
    # sky top, sky horizon, far hills, near hills, sun
    [(0.36, 0.58, 0.84), (0.82, 0.89, 0.94), (0.55, 0.65, 0.78), (0.20, 0.35, 0.22), (1.00, 0.97, 0.86)],
    [(0.30, 0.32, 0.55), (0.98, 0.66, 0.45), (0.55, 0.40, 0.55), (0.18, 0.14, 0.25), (1.00, 0.86, 0.55)],
    [(0.62, 0.70, 0.76), (0.90, 0.90, 0.86), (0.66, 0.72, 0.74), (0.30, 0.38, 0.40), (0.98, 0.96, 0.90)],
    [(0.20, 0.42, 0.70), (0.95, 0.85, 0.65), (0.62, 0.55, 0.60), (0.45, 0.32, 0.20), (1.00, 0.92, 0.70)],
    [(0.45, 0.62, 0.80), (0.92, 0.92, 0.86), (0.52, 0.62, 0.58), (0.36, 0.46, 0.22), (1.00, 1.00, 0.92)],
]


MONDRIAN = [
    (0.82, 0.15, 0.12),
    (0.10, 0.25, 0.58),
    (0.96, 0.82, 0.17),
    (0.93, 0.92, 0.88),
    (0.08, 0.08, 0.09),
]


def kinds_hint() -> str:
    return "valid kinds: " + ", ".join(TEXTURE_KINDS)


def canon(obj):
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
        return {str(k): canon(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | np.ndarray):
        return [canon(v) for v in obj]
    raise TypeError(f"cannot canonicalise {type(obj).__name__}")


def clip01(c) -> np.ndarray:
    return np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)


def jittered(rng: np.random.Generator, c, amount: float) -> list[float]:
    """Colour ``c`` with a small brightness and per-channel jitter."""
    c = np.asarray(c, dtype=np.float64)
    c = c * (1.0 + rng.normal(0.0, amount)) + rng.normal(0.0, amount * 0.35, 3)
    return [float(v) for v in clip01(c)]


def mix(a, b, t: float) -> list[float]:
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return [float(v) for v in clip01(a + (b - a) * t)]


def shaded(c, f: float) -> list[float]:
    return [float(v) for v in clip01(np.asarray(c, dtype=np.float64) * f)]


def lum(c) -> float:
    c = np.asarray(c, dtype=np.float64)
    return float(0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2])


def smoothstep(e0: float, e1: float, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def uv_grid(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre coordinates in tile units: x of shape (1, S), y of shape (S, 1)."""
    t = (np.arange(size, dtype=np.float64) + 0.5) / size
    return t[None, :], t[:, None]


def line_dist(t: np.ndarray, n: float) -> np.ndarray:
    """Distance (tile units) from ``t`` to the nearest of the lines ``k / n``."""
    f = t * n
    return np.abs(f - np.round(f)) / n


def spectral_noise(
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


def blob(rng: np.random.Generator, size: int, fx: float, fy: float | None = None) -> np.ndarray:
    """Smooth periodic noise with Gaussian spectrum: features about 1/f of the tile."""
    fy = fx if fy is None else fy
    return spectral_noise(
        rng,
        size,
        math.ceil(3 * fx) + 1,
        math.ceil(3 * fy) + 1,
        lambda kx, ky: np.exp(-0.5 * ((kx / fx) ** 2 + (ky / fy) ** 2)),
    )


def fbm(rng: np.random.Generator, size: int, beta: float, kmax: int, kmin: float = 1.0) -> np.ndarray:
    """Periodic fractal (1/f^beta amplitude) noise with frequencies kmin..kmax cycles per tile."""

    def amp(kx, ky):
        r = np.sqrt(kx * kx + ky * ky)
        return np.where((r >= kmin) & (r <= kmax), np.maximum(r, 1.0) ** (-beta), 0.0)

    return spectral_noise(rng, size, kmax, kmax, amp)


def oriented(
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

    return spectral_noise(rng, size, k, k, amp)


def level_dist_px(periodic: np.ndarray, kx: float, ky: float) -> np.ndarray:
    """Pixel distance to the nearest integer level of ``t = kx*x + ky*y + periodic``.

    Uses |t - round(t)| / |grad t| so lines keep a constant pixel width however the
    warp stretches them (no broken, aliased veins).
    """
    S = periodic.shape[0]
    x, y = uv_grid(S)
    t = kx * x + ky * y + periodic
    gx = (np.roll(periodic, -1, axis=1) - np.roll(periodic, 1, axis=1)) * 0.5 + kx / S
    gy = (np.roll(periodic, -1, axis=0) - np.roll(periodic, 1, axis=0)) * 0.5 + ky / S
    g = np.sqrt(gx * gx + gy * gy) + 1e-6
    return np.abs(t - np.round(t)) / g


def wrap_blur(img: np.ndarray, sigma_px: float) -> np.ndarray:
    """Gaussian blur with periodic (wrap-around) borders."""
    if sigma_px <= 0:
        return img
    pad = int(math.ceil(3 * sigma_px)) + 1
    widths = ((pad, pad), (pad, pad)) + ((0, 0),) * (img.ndim - 2)
    p = np.pad(img.astype(np.float32), widths, mode="wrap")
    b = cv2.GaussianBlur(p, (0, 0), sigma_px)
    return b[pad:-pad, pad:-pad].astype(np.float64)


def lerp(a, b, t) -> np.ndarray:
    """Blend colour(s) ``a`` -> ``b`` by weight map ``t`` (H, W) -> (H, W, 3)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    return a + (b - a) * t[..., None]


def to_uint8(img: np.ndarray) -> np.ndarray:
    return np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)


class Params:
    """Validated read access to a recipe."""

    def __init__(self, kind: str, params: dict):
        self.kind = kind
        self.p = params

    def _err(self, key: str, what: str) -> ValueError:
        return InputError(
            f"texture {self.kind!r}: param {key!r} {what} (got {self.p.get(key)!r}); {kinds_hint()}"
        )

    error = _err  # public: the kinds' modules (materials.py, ...) raise their own param errors with it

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
        return as_color(self.p[key], f"texture {self.kind!r}: param {key!r}")

    def colors(self, key: str, min_n: int) -> np.ndarray:
        v = self.p[key]
        if not isinstance(v, list | tuple) or len(v) < min_n:
            raise self._err(key, f"must be a list of at least {min_n} RGB colours")
        return np.stack([as_color(c, f"texture {self.kind!r}: param {key!r}") for c in v])


def as_color(v, where: str) -> np.ndarray:
    try:
        c = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        c = None
    if c is None or c.shape != (3,) or not np.all(np.isfinite(c)) or c.min() < 0 or c.max() > 1:
        raise InputError(f"{where}: colour must be 3 floats in [0, 1] (got {v!r}); {kinds_hint()}")
    return c


def read_palette(palette: dict | None, kind: str) -> tuple[list | None, list | None, list | None]:
    if palette is None:
        return None, None, None
    if not isinstance(palette, dict):
        raise InputError(f"palette for {kind!r} must be a dict or None (got {type(palette).__name__})")
    where = f"palette for {kind!r}"
    base = as_color(palette["base"], where + " 'base'").tolist() if palette.get("base") is not None else None
    acc = (
        as_color(palette["accent"], where + " 'accent'").tolist()
        if palette.get("accent") is not None
        else None
    )
    cols = None
    if palette.get("colors") is not None:
        raw = palette["colors"]
        if not isinstance(raw, list | tuple) or len(raw) == 0:
            raise InputError(f"{where} 'colors' must be a non-empty list of RGB colours")
        cols = [as_color(c, where + " 'colors'").tolist() for c in raw]
    return base, acc, cols


def pick_one(rng: np.random.Generator, seq):
    return seq[int(rng.integers(len(seq)))]

