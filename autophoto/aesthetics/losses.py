"""Training losses of the aesthetic model (Sec. 5, eq. 1-3) and their augmentations (Sec. 6.1).

* ``l_rank(s1, s2) = max(0, phi(s2) - phi(s1) + 1)``, s1 preferred (eq. 1);
* ``l_sim(s) = 0.5 (phi(s) - phi(s_min_crop))**2``, the minimal crop removing 1-5 px from
  each side (eq. 2, Sec. 6.1);
* ``l_expo(s) = l_rank(s, s_poorly_exposed)``, brightness x4 or x0.5 (eq. 2, Sec. 6.1);
* ``L = lambda l_rank(s1, s2) + (1 - lambda) (lambda_sim l_sim(s) + lambda_expo l_expo(s))``
  with s drawn uniformly from {s1, s2} for each pair, lambda = 0.6, lambda_sim = 0.875,
  lambda_expo = 0.125 (eq. 3).

Order of a training step (exposure acts on pixel values, so it must come BEFORE the
normalisation in :func:`~autophoto.aesthetics.model.preprocess`):

1. pick s per pair (:func:`choose_s`);
2. make a minimally cropped copy and a poorly exposed copy of each s, in uint8
   (:func:`make_robustness_batch`);
3. preprocess the groups s1, s2, s_crop, s_poor (s is one of s1 / s2, so phi(s) is read
   from their scores instead of being computed twice);
4. run ONE forward pass over their concatenation and split the scores;
5. :class:`AestheticLoss` on the five score tensors.

:func:`aesthetic_loss_step` does 1-5. The minimal crop is taken in pixels of the images as
given; pass images at the model's input size (the simulated loaders render at it) for the
paper's 1-5 px at 224 px. Cropping (unlike exposure) commutes with the per-channel
normalisation, so :func:`minimal_crop_tensor` may also run on preprocessed tensors.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ..constants import (
    AES_LAMBDA,
    AES_LAMBDA_EXPO,
    AES_LAMBDA_SIM,
    AES_RANK_MARGIN,
    EXPOSURE_OVER,
    EXPOSURE_UNDER,
    MIN_CROP_PX,
)
from ..errors import InputError
from .model import ModelPreset, get_preset, preprocess

__all__ = [
    "AES_LAMBDA",
    "AES_LAMBDA_EXPO",
    "AES_LAMBDA_SIM",
    "AES_RANK_MARGIN",
    "EXPOSURE_OVER",
    "EXPOSURE_UNDER",
    "MIN_CROP_PX",
    "AestheticLoss",
    "RobustnessBatch",
    "aesthetic_loss_step",
    "choose_s",
    "exposure",
    "expo_loss",
    "make_robustness_batch",
    "minimal_crop",
    "minimal_crop_tensor",
    "poorly_exposed",
    "rank_loss",
    "sim_loss",
]


# --- The loss terms (Sec. 5) -----------------------------------------------------------------
def rank_loss(phi_pos: torch.Tensor, phi_neg: torch.Tensor, margin: float = AES_RANK_MARGIN) -> torch.Tensor:
    """Pairwise hinge (eq. 1): ``mean(max(0, phi_neg - phi_pos + margin))``, phi_pos = the
    preferred image's score."""
    return torch.clamp(phi_neg - phi_pos + margin, min=0).mean()


def sim_loss(phi: torch.Tensor, phi_min_crop: torch.Tensor) -> torch.Tensor:
    """Minimal-crop similarity (eq. 2): ``mean(0.5 (phi - phi_min_crop)**2)``."""
    return (0.5 * (phi - phi_min_crop) ** 2).mean()


def expo_loss(phi: torch.Tensor, phi_poorly_exposed: torch.Tensor, margin: float = AES_RANK_MARGIN) -> torch.Tensor:
    """Exposure ranking (eq. 2): the well-exposed image beats its poorly exposed copy."""
    return rank_loss(phi, phi_poorly_exposed, margin)


class AestheticLoss(nn.Module):
    """``L = lam rank(phi1, phi2) + (1 - lam) (lam_sim sim(phi_s, phi_s_crop) + lam_expo
    expo(phi_s, phi_s_poor))`` (eq. 3). ``forward`` takes already computed scores (each (B,))
    and returns ``(total, components)`` with float components rank, sim, expo, robust, total."""

    def __init__(self, lam: float = AES_LAMBDA, lam_sim: float = AES_LAMBDA_SIM,
                 lam_expo: float = AES_LAMBDA_EXPO, margin: float = AES_RANK_MARGIN):
        super().__init__()
        self.lam, self.lam_sim, self.lam_expo, self.margin = float(lam), float(lam_sim), float(lam_expo), float(margin)

    def forward(self, phi1, phi2, phi_s, phi_s_crop, phi_s_poor):
        rank = rank_loss(phi1, phi2, self.margin)
        sim = sim_loss(phi_s, phi_s_crop)
        expo = expo_loss(phi_s, phi_s_poor, self.margin)
        robust = self.lam_sim * sim + self.lam_expo * expo
        total = self.lam * rank + (1 - self.lam) * robust
        parts = {"rank": rank, "sim": sim, "expo": expo, "robust": robust, "total": total}
        return total, {k: float(v.detach()) for k, v in parts.items()}

    def extra_repr(self) -> str:
        return f"lam={self.lam}, lam_sim={self.lam_sim}, lam_expo={self.lam_expo}, margin={self.margin}"


# --- Augmentations (Sec. 6.1) ----------------------------------------------------------------
def _check_uint8_image(img, what="image"):
    if not isinstance(img, np.ndarray) or img.ndim != 3 or img.shape[2] != 3:
        shape = getattr(img, "shape", type(img).__name__)
        raise InputError(f"{what}: expected (H, W, 3) RGB uint8 numpy array, got {shape}")
    if img.dtype != np.uint8:
        raise InputError(f"{what}: expected uint8 0-255; convert with (img*255).astype(np.uint8) "
                         f"(for floats in 0-1); got dtype {img.dtype}")


def _draw_box(h: int, w: int, cuts) -> tuple[int, int, int, int]:
    left, top, right, bottom = (int(c) for c in cuts)
    return left, top, w - right, h - bottom


def minimal_crop(img, rng=None, return_box: bool = False, px: tuple[int, int] = MIN_CROP_PX):
    """Minimal crop (Sec. 6.1): cut between ``px[0]`` and ``px[1]`` pixels (inclusive, drawn
    independently) off EACH side, then resize back to the original size (INTER_LINEAR).

    ``img``: a uint8 (H, W, 3) numpy image (``rng`` a ``np.random.Generator`` or seed) or a
    (B, C, H, W) torch tensor (dispatched to :func:`minimal_crop_tensor`, ``rng`` a
    ``torch.Generator`` or None). With ``return_box`` also returns the kept box
    ``(x0, y0, x1, y1)`` (exclusive ends) in the input's pixels.
    """
    if isinstance(img, torch.Tensor):
        return minimal_crop_tensor(img, rng, return_boxes=return_box, px=px)
    _check_uint8_image(img)
    lo, hi = px
    h, w = img.shape[:2]
    if h <= 2 * hi or w <= 2 * hi:
        raise InputError(f"image of shape {img.shape} is too small for a {lo}-{hi} px crop on each side")
    rng = np.random.default_rng(rng)
    x0, y0, x1, y1 = box = _draw_box(h, w, rng.integers(lo, hi + 1, size=4))
    out = cv2.resize(np.ascontiguousarray(img[y0:y1, x0:x1]), (w, h), interpolation=cv2.INTER_LINEAR)
    return (out, box) if return_box else out


def minimal_crop_tensor(x: torch.Tensor, generator: torch.Generator | None = None, return_boxes: bool = False,
                        px: tuple[int, int] = MIN_CROP_PX):
    """Batched minimal crop of a (B, C, H, W) float tensor: a per-sample crop of ``px[0]`` to
    ``px[1]`` px off each side, resized back with ``F.interpolate(bilinear,
    align_corners=False)``. Differentiable in ``x``. With ``return_boxes`` also returns the
    (B, 4) int tensor of kept boxes ``(x0, y0, x1, y1)``."""
    if not isinstance(x, torch.Tensor) or x.ndim != 4:
        raise InputError(f"expected a (B, C, H, W) tensor, got {getattr(x, 'shape', type(x).__name__)}")
    if not x.is_floating_point():
        raise InputError(f"expected a float tensor, got {x.dtype}; use minimal_crop on uint8 numpy images")
    lo, hi = px
    b, _, h, w = x.shape
    if h <= 2 * hi or w <= 2 * hi:
        raise InputError(f"tensor of shape {tuple(x.shape)} is too small for a {lo}-{hi} px crop on each side")
    cuts = torch.randint(lo, hi + 1, (b, 4), generator=generator)
    boxes = torch.stack([cuts[:, 0], cuts[:, 1], w - cuts[:, 2], h - cuts[:, 3]], dim=1)
    out = torch.cat([F.interpolate(x[i:i + 1, :, y0:y1, x0:x1], size=(h, w), mode="bilinear", align_corners=False)
                     for i, (x0, y0, x1, y1) in enumerate(boxes.tolist())], dim=0) if b else x.clone()
    return (out, boxes) if return_boxes else out


def exposure(img: np.ndarray, gain: float) -> np.ndarray:
    """A brightness change (Sec. 6.1): ``clip(img * gain, 0, 255)`` rounded half up, uint8
    (the same formula as the renderer's ``apply_exposure``). x4 over-exposes, x0.5 under-exposes."""
    _check_uint8_image(img)
    if not gain > 0:
        raise InputError(f"exposure gain must be > 0, got {gain}")
    return np.clip(np.floor(img.astype(np.float32) * np.float32(gain) + 0.5), 0, 255).astype(np.uint8)


def poorly_exposed(img: np.ndarray, rng=None, return_gain: bool = False):
    """Over- (x4) or under-exposed (x0.5) copy of ``img``, each with probability 1/2.

    The paper (Sec. 6.1) gives the two gains but not how they are mixed; we choose one of
    them uniformly per image."""
    rng = np.random.default_rng(rng)
    gain = EXPOSURE_OVER if rng.random() < 0.5 else EXPOSURE_UNDER
    out = exposure(img, gain)
    return (out, gain) if return_gain else out


# --- One training step ---------------------------------------------------------------------
def choose_s(n: int, rng=None) -> np.ndarray:
    """For each of ``n`` pairs, which image is s (eq. 3): 0 = s1, 1 = s2, uniformly."""
    return np.random.default_rng(rng).integers(0, 2, size=int(n))


@dataclass
class RobustnessBatch:
    """The robustness images of a batch of pairs, all uint8 (H, W, 3) lists: ``s`` (the chosen
    image of each pair), ``s_crop`` (its minimal crop), ``s_poor`` (its poorly exposed copy);
    ``which`` (0 = s1, 1 = s2), ``boxes`` (kept crop boxes) and ``gains`` (exposure gains)."""

    s: list
    s_crop: list
    s_poor: list
    which: np.ndarray
    boxes: list
    gains: np.ndarray


def _rgb(img):
    return img.rgb if hasattr(img, "rgb") and not isinstance(img, np.ndarray) else img


def make_robustness_batch(images1, images2, rng=None) -> RobustnessBatch:
    """Steps 1-2 of a training step on uint8 images: choose s per pair, then its minimally
    cropped and poorly exposed copies (pixel space, before any normalisation)."""
    if len(images1) != len(images2):
        raise InputError(f"images1 and images2 must pair up, got {len(images1)} and {len(images2)} images")
    if len(images1) == 0:
        raise InputError("empty batch: pass at least one pair")
    rng = np.random.default_rng(rng)
    which = choose_s(len(images1), rng)
    s, crops, poors, boxes, gains = [], [], [], [], []
    for i, k in enumerate(which):
        img = _rgb(images1[i] if k == 0 else images2[i])
        c, box = minimal_crop(img, rng, return_box=True)
        p, g = poorly_exposed(img, rng, return_gain=True)
        s.append(img)
        crops.append(c)
        poors.append(p)
        boxes.append(box)
        gains.append(g)
    return RobustnessBatch(s, crops, poors, which, boxes, np.array(gains, dtype=np.float32))


def aesthetic_loss_step(model: nn.Module, images1, images2, rng=None, preset: str | ModelPreset | None = None,
                        loss_fn: AestheticLoss | None = None, device=None):
    """The full loss (eq. 3) of pairs ``(images1[i] preferred over images2[i])`` of uint8 RGB
    images (arrays or objects with ``.rgb``), with ONE forward pass of ``model``.

    s is always one of the pair, so its score is taken from phi1 / phi2 of the same pass
    rather than scored twice: the pass covers four groups (s1, s2, s_crop, s_poor), 4B images.
    Returns ``(total, components, batch)``; call ``total.backward()`` yourself."""
    p = get_preset(preset if preset is not None else (getattr(model, "preset", None) or model.preset_name))
    loss_fn = loss_fn or AestheticLoss()
    rb = make_robustness_batch(images1, images2, rng)
    n = len(rb.s)
    if device is None:
        device = next(model.parameters()).device
    x = torch.cat([preprocess(list(g), p, device=device) for g in (images1, images2, rb.s_crop, rb.s_poor)])
    phi1, phi2, phi_c, phi_p = model(x).split(n)
    phi_s = torch.where(torch.as_tensor(rb.which == 0, device=phi1.device), phi1, phi2)
    total, parts = loss_fn(phi1, phi2, phi_s, phi_c, phi_p)
    return total, parts, rb
