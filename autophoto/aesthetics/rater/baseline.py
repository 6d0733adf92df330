"""The control: global pixel statistics and a quadratic ridge regression on them
(:class:`PixelBaseline`)."""

from __future__ import annotations

import math

import numpy as np

from ...errors import InputError
from .terms import LUMA

# ------------------------------------------------------------------------------ pixel baseline
PIXEL_STAT_NAMES = ("lum_mean", "lum_std", "lum_p95_p5", "colourfulness", "saturation_mean", "gradient_energy") + tuple(
    f"lum_grid_{r}{c}" for r in range(3) for c in range(3))


def pixel_statistics(rgb: np.ndarray) -> np.ndarray:
    """Global pixel statistics of a uint8 RGB image (float64, :data:`PIXEL_STAT_NAMES`):
    mean, std and 5-95 % range of luminance, Hasler-Suesstrunk colourfulness / 100, mean HSV
    saturation, gradient energy (mean |grad Y|, x 10), and the mean luminance of a 3x3 grid."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise InputError(f"rgb must be (H, W, 3), got {rgb.shape}")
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
            raise InputError(f"need X (n, d) and y (n,) with n >= 8; got {x.shape} and {y.shape}")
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
