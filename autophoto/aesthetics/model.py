"""The aesthetic model phi: an anti-aliased ResNet18 with a scalar score head (Sec. 5, 6.1).

Architecture (Sec. 6.1 "Architecture"; details from the authors' code, REFERENCE.md): ResNet18
(BasicBlock, [2, 2, 2, 2]) anti-aliased with blur pooling (Zhang 2019, "Making Convnets
Shift-Invariant Again"), binomial filter of size 3:

* stem: conv 7x7 stride 2 -> BN -> ReLU -> MaxPool(k=2, stride 1) -> BlurPool(stride 2);
* each stride-2 block: conv1 3x3 at stride 1 -> BN -> ReLU -> BlurPool(stride 2) -> conv2 -> BN,
  shortcut BlurPool(stride 2) -> conv 1x1 -> BN;
* head: global average pool of the last stage -> Linear(8w, 1), the aesthetic score.

The agent's features (Sec. 6.2) are the global-average-pooled outputs of the four stages,
concatenated (960 values at width 64, 480 at the cpu preset's width 32); the ablation uses the last stage only (512).

Everything here takes uint8 RGB images through :func:`preprocess`, the ONE place where images
are resized and normalised, so that training, scoring and the environment see identical inputs.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ..cards import plain_json, verify_artifact
from ..constants import IMAGENET_MEAN, IMAGENET_STD, PAPER_IMAGE_SIZE
from ..errors import InputError, InputTypeError, MissingFileError, load_error

# --- Architecture constants (Sec. 6.1; REFERENCE.md "Aesthetic model") -------------------
RESNET18_LAYERS = (2, 2, 2, 2)  # Sec. 6.1: ResNet18 = BasicBlock x [2, 2, 2, 2]
BLUR_FILTER_SIZE = 3  # Sec. 6.1 anti-aliasing (Zhang 2019); size 3 = [1, 2, 1] in the authors' code
PAPER_WIDTH = 64  # standard ResNet18 widths 64, 128, 256, 512

CHECKPOINT_FORMAT = "autophoto-aesthetic-v1"
REGENERATE_HINT = "regenerate it with `autophoto aesthetics train --preset cpu --out DIR`"
FEATURE_LAYERS = ("multi", "last")


def _check_width(width):
    if not isinstance(width, (int, np.integer)) or isinstance(width, bool) or width <= 0 or width % 8:
        raise InputError(f"width must be a positive multiple of 8, got {width!r}")


# --- Presets ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class ModelPreset:
    """A model size and its input convention: ``width`` channels in the first stage,
    ``input_size`` px square inputs, per-channel ``mean`` / ``std`` on [0, 1] RGB values.
    ``channels_last`` selects the NHWC memory format for inference on CPU (faster there)."""

    name: str
    width: int
    input_size: int
    mean: tuple[float, float, float] = IMAGENET_MEAN
    std: tuple[float, float, float] = IMAGENET_STD
    channels_last: bool = True

    def __post_init__(self):
        _check_width(self.width)
        if not isinstance(self.input_size, (int, np.integer)) or self.input_size < 32:
            raise InputError(f"input_size must be an integer >= 32, got {self.input_size!r}")
        for n in ("mean", "std"):
            v = getattr(self, n)
            if len(v) != 3:
                raise InputError(f"{n} must have 3 values (R, G, B), got {v!r}")
            object.__setattr__(self, n, tuple(float(a) for a in v))
        if min(self.std) <= 0:
            raise InputError(f"std must be > 0, got {self.std}")


PRESETS: dict[str, ModelPreset] = {
    # Sec. 6.1: ResNet18 at 224x224 with ImageNet normalisation, as the authors ran it.
    "paper": ModelPreset("paper", PAPER_WIDTH, PAPER_IMAGE_SIZE),
    # Chosen by measurement: bench_model (eval forward, scores + features), torch 2.13 CPU,
    # torch.set_num_threads(2), 2-core AMD EPYC Zen1 VM, no other load, median of 3 runs,
    # ms per image at batch 8, eager / channels_last:
    #   width 32:  96 px 2.6 / 2.2   112 px 3.9 / 3.0   128 px 4.1 / 3.5   224 px 12.8 / 8.8
    #   width 64:  96 px 6.5 / 5.8   112 px 8.3 / 6.8   128 px 10.1 / 8.5  224 px 35.8 / 26.1
    # The budget is <= 5 ms/image at batch 8. Width 64 misses it at every size; width 32 at
    # 128 px is the largest measured input that meets it, in both memory formats (3.5 ms
    # channels_last, ~30 % headroom), and 128 px is the renderer's default view size, so
    # environment views need no resize. At batch 1 the same model costs 6.5 ms channels_last.
    "cpu": ModelPreset("cpu", 32, 128),
}


def get_preset(preset: str | ModelPreset) -> ModelPreset:
    """The :class:`ModelPreset` named ``preset`` (or ``preset`` itself)."""
    if isinstance(preset, ModelPreset):
        return preset
    if isinstance(preset, str) and preset in PRESETS:
        return PRESETS[preset]
    raise InputError(f"unknown model preset {preset!r}; valid presets: {', '.join(PRESETS)} "
                     "(or pass a ModelPreset)")


# --- Layers ----------------------------------------------------------------------------------
def _binomial(n: int) -> np.ndarray:
    return np.array([math.comb(n - 1, k) for k in range(n)], dtype=np.float64)


class BlurPool2d(nn.Module):
    """Anti-aliased downsampling (Zhang 2019): a depthwise binomial blur, then subsampling.

    The filter is the outer product of the binomial row (``[1, 2, 1]`` for ``filt_size=3``)
    normalised to sum 1 (``/16``), applied with reflect padding and ``stride``. It is a
    (non-learnable, non-persistent) buffer ``filt`` of shape (channels, 1, k, k).
    """

    def __init__(self, channels: int, stride: int = 2, filt_size: int = BLUR_FILTER_SIZE):
        super().__init__()
        if not 1 <= filt_size <= 7:
            raise InputError(f"filt_size must be in 1..7, got {filt_size}")
        self.channels, self.stride, self.filt_size = int(channels), int(stride), int(filt_size)
        a = _binomial(filt_size)
        filt = torch.tensor(np.outer(a, a) / np.outer(a, a).sum(), dtype=torch.float32)
        self.register_buffer("filt", filt[None, None].repeat(self.channels, 1, 1, 1), persistent=False)
        p = (filt_size - 1) / 2
        self.pad = (int(p), int(math.ceil(p)), int(p), int(math.ceil(p)))  # left, right, top, bottom

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.filt_size == 1:
            return x[:, :, :: self.stride, :: self.stride]
        x = F.pad(x, self.pad, mode="reflect")
        return F.conv2d(x, self.filt.to(dtype=x.dtype), stride=self.stride, groups=self.channels)

    def extra_repr(self) -> str:
        return f"channels={self.channels}, stride={self.stride}, filt_size={self.filt_size}"


def without_blur(model: nn.Module) -> nn.Module:
    """A copy of ``model`` whose :class:`BlurPool2d` layers subsample without their blur (plain
    strided subsampling, what a ResNet without anti-aliasing does): the same weights, so the
    difference in shift stability is the blur's alone (notebook 01, Zhang 2019)."""
    import copy

    bare = copy.deepcopy(model)
    for m in bare.modules():
        if isinstance(m, BlurPool2d):
            m.filt_size = 1
    return bare


def _conv3x3(cin, cout, stride=1):
    return nn.Conv2d(cin, cout, 3, stride=stride, padding=1, bias=False)


class BasicBlock(nn.Module):
    """ResNet BasicBlock, anti-aliased when ``stride == 2``: conv1 runs at stride 1 and conv2
    is preceded by a stride-2 BlurPool; the shortcut is BlurPool -> 1x1 conv -> BN."""

    def __init__(self, cin: int, cout: int, stride: int = 1):
        super().__init__()
        self.conv1 = _conv3x3(cin, cout)
        self.bn1 = nn.BatchNorm2d(cout)
        self.relu = nn.ReLU(inplace=True)
        self.blur = BlurPool2d(cout, stride=stride) if stride != 1 else nn.Identity()
        self.conv2 = _conv3x3(cout, cout)
        self.bn2 = nn.BatchNorm2d(cout)
        if stride != 1 or cin != cout:
            layers = [BlurPool2d(cin, stride=stride)] if stride != 1 else []
            layers += [nn.Conv2d(cin, cout, 1, bias=False), nn.BatchNorm2d(cout)]
            self.downsample = nn.Sequential(*layers)
        else:
            self.downsample = nn.Identity()

    def forward(self, x):
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(self.blur(out)))
        return self.relu(out + self.downsample(x))


# --- The network -----------------------------------------------------------------------------
class AestheticNet(nn.Module):
    """Anti-aliased ResNet18 (widths w, 2w, 4w, 8w) with a scalar aesthetic score head.

    ``width`` may be any positive multiple of 8 (64 = the standard ResNet18). Inputs are
    preprocessed (B, 3, S, S) float tensors (:func:`preprocess`), S >= 32.
    ``preset_name`` records which preset the weights belong to (set by :func:`make_model`);
    ``self.preset`` holds the :class:`ModelPreset` when known.
    """

    def __init__(self, width: int = PAPER_WIDTH, preset_name: str | None = None,
                 zero_init_residual: bool = True):
        super().__init__()
        _check_width(width)
        self.width = int(width)
        self.preset_name = preset_name
        self.preset: ModelPreset | None = PRESETS.get(preset_name) if preset_name else None
        w = self.width
        self.widths = (w, 2 * w, 4 * w, 8 * w)
        self.stem = nn.Sequential(
            nn.Conv2d(3, w, 7, stride=2, padding=3, bias=False),
            nn.BatchNorm2d(w),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(kernel_size=2, stride=1),
            BlurPool2d(w, stride=2),
        )
        stages, cin = [], w
        for i, (cout, n) in enumerate(zip(self.widths, RESNET18_LAYERS)):
            blocks = [BasicBlock(cin, cout, stride=1 if i == 0 else 2)]
            blocks += [BasicBlock(cout, cout) for _ in range(n - 1)]
            stages.append(nn.Sequential(*blocks))
            cin = cout
        self.layer1, self.layer2, self.layer3, self.layer4 = stages
        self.fc = nn.Linear(self.widths[-1], 1)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
            elif isinstance(m, nn.BatchNorm2d):
                nn.init.ones_(m.weight)
                nn.init.zeros_(m.bias)
        if zero_init_residual:  # each residual branch starts as zero (Goyal et al. 2017)
            for m in self.modules():
                if isinstance(m, BasicBlock):
                    nn.init.zeros_(m.bn2.weight)

    @property
    def stages(self) -> tuple[nn.Module, nn.Module, nn.Module, nn.Module]:
        return (self.layer1, self.layer2, self.layer3, self.layer4)

    def feature_dim(self, layers: str = "multi") -> int:
        _check_layers(layers)
        return sum(self.widths) if layers == "multi" else self.widths[-1]

    def _pooled(self, x: torch.Tensor) -> list[torch.Tensor]:
        if x.ndim != 4 or x.shape[1] != 3:
            raise InputError(f"expected a (B, 3, S, S) preprocessed tensor, got shape {tuple(x.shape)}; "
                             "use autophoto.aesthetics.preprocess on uint8 RGB images")
        x = self.stem(x)
        pooled = []
        for stage in self.stages:
            x = stage(x)
            pooled.append(x.mean(dim=(2, 3)))
        return pooled

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Aesthetic scores, shape (B,)."""
        return self.fc(self._pooled(x)[-1]).squeeze(1)

    def features(self, x: torch.Tensor, layers: str = "multi") -> torch.Tensor:
        """Agent features (B, F): 'multi' = the four pooled stages concatenated (Sec. 6.2),
        'last' = the pooled last stage."""
        _check_layers(layers)
        pooled = self._pooled(x)
        return torch.cat(pooled, dim=1) if layers == "multi" else pooled[-1]

    def score_and_features(self, x: torch.Tensor, layers: str = "multi") -> tuple[torch.Tensor, torch.Tensor]:
        """``(scores (B,), features (B, F))`` from one forward pass."""
        _check_layers(layers)
        pooled = self._pooled(x)
        feats = torch.cat(pooled, dim=1) if layers == "multi" else pooled[-1]
        return self.fc(pooled[-1]).squeeze(1), feats


def _check_layers(layers):
    if layers not in FEATURE_LAYERS:
        raise InputError(f"unknown layers {layers!r}; valid values: {', '.join(map(repr, FEATURE_LAYERS))}")


def make_model(preset: str | ModelPreset = "cpu") -> AestheticNet:
    """A freshly initialised :class:`AestheticNet` for ``preset`` (a name in :data:`PRESETS`
    or a :class:`ModelPreset`)."""
    p = get_preset(preset)
    model = AestheticNet(width=p.width, preset_name=p.name)
    model.preset = p
    return model


# --- Preprocessing ---------------------------------------------------------------------------
def _check_image(img, where: str) -> np.ndarray:
    if hasattr(img, "rgb") and not isinstance(img, np.ndarray):
        img = img.rgb
    if isinstance(img, torch.Tensor):
        raise InputTypeError(f"{where}: got a torch.Tensor; pass uint8 numpy images (H, W, 3) RGB, "
                             "e.g. tensor.cpu().numpy()")
    if not isinstance(img, np.ndarray):
        raise InputTypeError(f"{where}: expected a numpy (H, W, 3) uint8 RGB image or an object with .rgb, "
                             f"got {type(img).__name__}")
    if img.ndim != 3 or img.shape[2] != 3:
        hint = {2: " (grayscale? stack it: np.repeat(img[..., None], 3, axis=2))"}.get(img.ndim, "")
        if img.ndim == 3 and img.shape[2] == 4:
            hint = " (RGBA? drop alpha: img[..., :3])"
        raise InputError(f"{where}: expected (H, W, 3) RGB, got shape {img.shape}{hint}")
    _check_dtype(img, where)
    if img.shape[0] == 0 or img.shape[1] == 0:
        raise InputError(f"{where}: zero-size image of shape {img.shape}")
    return img


def _check_dtype(arr: np.ndarray, where: str):
    if arr.dtype != np.uint8:
        if np.issubdtype(arr.dtype, np.floating):
            hint = "convert with (img*255).astype(np.uint8) (for floats in 0-1)"
        else:
            hint = "convert with np.clip(img, 0, 255).astype(np.uint8)"
        raise InputError(f"{where}: expected uint8 0-255; {hint}; got dtype {arr.dtype}")


def _resize(img: np.ndarray, size: int) -> np.ndarray:
    """Resize to size x size: INTER_AREA along axes that shrink, INTER_LINEAR along axes that grow."""
    h, w = img.shape[:2]
    if h == size and w == size:
        return img
    img = np.ascontiguousarray(img)
    if h >= size and w >= size:
        return cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)
    if h <= size and w <= size:
        return cv2.resize(img, (size, size), interpolation=cv2.INTER_LINEAR)
    # one axis shrinks, the other grows: shrink first (area), then grow (linear)
    if h > size:
        img = cv2.resize(img, (w, size), interpolation=cv2.INTER_AREA)
    else:
        img = cv2.resize(img, (size, h), interpolation=cv2.INTER_AREA)
    return cv2.resize(img, (size, size), interpolation=cv2.INTER_LINEAR)


def _to_uint8_batch(images, size: int) -> np.ndarray:
    """(B, size, size, 3) uint8 from any accepted image input."""
    if isinstance(images, torch.Tensor):
        raise InputTypeError("got a torch.Tensor; pass uint8 numpy images (H, W, 3) or (B, H, W, 3) RGB, "
                             "e.g. tensor.cpu().numpy(); preprocessed (B, 3, S, S) tensors go to the model directly")
    if isinstance(images, np.ndarray):
        if images.ndim == 4:
            if images.shape[-1] != 3:
                raise InputError(f"expected (B, H, W, 3) RGB, got shape {images.shape}")
            _check_dtype(images, "images")
            if images.shape[0] == 0:
                raise InputError("empty batch: got 0 images")
            if images.shape[1] == 0 or images.shape[2] == 0:
                raise InputError(f"zero-size images of shape {images.shape}")
            if images.shape[1:3] == (size, size):
                return images
            return np.stack([_resize(im, size) for im in images])
        return _resize(_check_image(images, "image"), size)[None]
    if hasattr(images, "rgb"):
        return _resize(_check_image(images, "image"), size)[None]
    if isinstance(images, (str, bytes)) or not isinstance(images, Sequence):
        raise InputTypeError(f"expected a uint8 (H, W, 3) RGB array, a (B, H, W, 3) array, an object with .rgb "
                             f"or a list of those, got {type(images).__name__}")
    if len(images) == 0:
        raise InputError("empty list of images: pass at least one (H, W, 3) uint8 RGB image")
    return np.stack([_resize(_check_image(im, f"image {i}"), size) for i, im in enumerate(images)])


def preprocess(images, preset: str | ModelPreset, device=None) -> torch.Tensor:
    """The model input for ``images``: a float32 contiguous (B, 3, S, S) tensor.

    ``images``: one (H, W, 3) uint8 RGB array, a (B, H, W, 3) uint8 array, an object with an
    ``.rgb`` attribute (a :class:`autophoto.world.render.View`) or a list of any of these (sizes
    may differ). Each image is resized to S x S (``preset.input_size``; INTER_AREA when
    shrinking, INTER_LINEAR when enlarging), scaled to [0, 1] and normalised with the preset's
    mean / std.
    """
    p = get_preset(preset)
    batch = np.ascontiguousarray(_to_uint8_batch(images, p.input_size))
    if not batch.flags.writeable:  # torch.from_numpy warns on read-only arrays (cached views)
        batch = batch.copy()
    t = torch.from_numpy(batch)
    if device is not None:
        t = t.to(device)
    x = t.permute(0, 3, 1, 2).to(torch.float32).div_(255.0)
    mean = torch.tensor(p.mean, dtype=torch.float32, device=x.device).view(1, 3, 1, 1)
    std = torch.tensor(p.std, dtype=torch.float32, device=x.device).view(1, 3, 1, 1)
    return x.sub_(mean).div_(std).contiguous()


# --- Checkpoints -----------------------------------------------------------------------------
def _model_preset(model: AestheticNet) -> ModelPreset | None:
    p = getattr(model, "preset", None)
    if p is None and model.preset_name in PRESETS:
        p = PRESETS[model.preset_name]
    return p


def weights_payload(model: AestheticNet, card: dict | None = None, fp16: bool = True) -> dict:
    """What a weights file of ``model`` holds (see :func:`save_weights`); ``torch.save`` it."""
    if not isinstance(model, AestheticNet):
        raise InputTypeError(f"expected an AestheticNet, got {type(model).__name__}")
    if card is not None and not isinstance(card, dict):
        raise InputTypeError(f"card must be a dict or None, got {type(card).__name__}")
    card = None if card is None else plain_json(card, "card")  # what weights_only loading reads back
    sd = {}
    for k, v in model.state_dict().items():
        v = v.detach().to("cpu")
        if fp16 and v.is_floating_point():
            v = v.to(torch.float16)
        sd[k] = v.clone().contiguous()
    p = _model_preset(model)
    payload = {
        "format": CHECKPOINT_FORMAT,
        "preset": model.preset_name,
        "preset_spec": None if p is None else {**asdict(p), "mean": list(p.mean), "std": list(p.std)},
        "width": model.width,
        "state_dict": sd,
        "card": card,
    }
    return payload


def save_weights(model: AestheticNet, path, card: dict | None = None, fp16: bool = True) -> Path:
    """Write ``model`` to ``path`` atomically (temp file in the same folder + ``os.replace``).

    The file is a plain dict ``{"format", "preset", "preset_spec", "width", "state_dict",
    "card"}`` that ``torch.load(..., weights_only=True)`` reads. With ``fp16`` the floating
    tensors (BN buffers included) are stored as float16, integer buffers
    (``num_batches_tracked``) unchanged. ``card`` (a model card: data, steps, metrics) may hold
    only JSON values (None/bool/int/float/str/list/dict; a tuple is stored as a list).
    """
    from .._io import atomic_write

    payload = weights_payload(model, card, fp16)
    return atomic_write(path, lambda f: torch.save(payload, f))


def _bad_checkpoint(path, why: str) -> ValueError:
    return InputError(f"{path} is not an autophoto aesthetic checkpoint or is corrupt ({why}); {REGENERATE_HINT}")


def load_checkpoint(path, map_location="cpu") -> dict:
    """The raw checkpoint dict of ``path`` (validated; tensors as stored)."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"no aesthetic checkpoint at {path}; {REGENERATE_HINT}")
    verify_artifact(path)  # against the SHA-256 of its card, when it has one (shipped files always)
    try:
        ck = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as e:  # truncated zip, random bytes, foreign pickles ...
        raise _bad_checkpoint(path, load_error(e)) from None
    if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
        got = ck.get("format") if isinstance(ck, dict) else type(ck).__name__
        raise _bad_checkpoint(path, f"format {got!r}, expected {CHECKPOINT_FORMAT!r}")
    if not isinstance(ck.get("state_dict"), dict) or not isinstance(ck.get("width"), int):
        raise _bad_checkpoint(path, "missing state_dict or width")
    return ck


def load_weights(path, map_location="cpu") -> AestheticNet:
    """The :class:`AestheticNet` saved by :func:`save_weights` at ``path``, float32, eval mode.
    ``model.card`` holds the saved card."""
    ck = load_checkpoint(path, map_location)
    try:
        spec = ck.get("preset_spec")
        preset = ModelPreset(**{**spec, "mean": tuple(spec["mean"]), "std": tuple(spec["std"])}) if spec else None
        model = AestheticNet(width=ck["width"], preset_name=ck.get("preset"))
        if preset is not None:
            model.preset = preset
        sd = {k: (v.to(torch.float32) if v.is_floating_point() else v) for k, v in ck["state_dict"].items()}
        model.load_state_dict(sd, strict=True)
    except (RuntimeError, TypeError, ValueError, KeyError, AttributeError) as e:
        raise _bad_checkpoint(path, f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}") from e
    model.card = ck.get("card")
    return model.to(map_location).eval()


# --- Scoring ---------------------------------------------------------------------------------
def weights_hash(model: nn.Module, preset_name: str | None = None, n_hex: int = 16) -> str:
    """A stable short hex hash of the weights: sha256 over the state dict (sorted keys; name,
    dtype, shape and bytes of each tensor) and the preset name."""
    h = hashlib.sha256()
    sd = model.state_dict()
    for k in sorted(sd):
        v = sd[k].detach().to("cpu").contiguous()
        h.update(f"{k}|{v.dtype}|{tuple(v.shape)}|".encode())
        h.update(v.reshape(-1).view(torch.uint8).numpy().tobytes())
    h.update(f"preset={preset_name}".encode())
    return h.hexdigest()[:n_hex]


class Scorer:
    """Scores (and features) of uint8 RGB images with a model, in eval mode, under
    ``torch.inference_mode()``, in batches of ``batch_size``.

    The model is moved to ``device`` (None: 'cuda' when available, else 'cpu') and put in eval
    mode; on CPU it runs channels_last when the preset asks for it. ``preset`` defaults to the
    model's own preset.
    """

    def __init__(self, model: AestheticNet, preset: str | ModelPreset | None = None, device=None,
                 batch_size: int = 64):
        if preset is None:
            preset = _model_preset(model)
            if preset is None:
                raise InputError("the model has no preset; pass preset= (a name or a ModelPreset)")
        self.preset = get_preset(preset)
        if self.preset.width != model.width:
            raise InputError(f"preset {self.preset.name!r} has width {self.preset.width} but the model has "
                             f"width {model.width}")
        if not isinstance(batch_size, int) or batch_size < 1:
            raise InputError(f"batch_size must be a positive integer, got {batch_size!r}")
        self.device = torch.device(device if device is not None else ("cuda" if torch.cuda.is_available() else "cpu"))
        self.batch_size = batch_size
        self.channels_last = self.preset.channels_last and self.device.type == "cpu"
        fmt = torch.channels_last if self.channels_last else torch.contiguous_format
        self.model = model.to(self.device, memory_format=fmt).eval()
        self._hash_key = None
        self._hash = None

    @property
    def hash(self) -> str:
        """:func:`weights_hash` of the model (recomputed when a weight changed in place)."""
        try:
            key = tuple((id(t), t._version) for t in self.model.state_dict(keep_vars=True).values())  # noqa: SLF001 - torch: a tensor's in-place version counter (no public API)
        except RuntimeError:  # inference tensors have no version counter
            key = None
        if key is None or key != self._hash_key:
            self._hash, self._hash_key = weights_hash(self.model, self.preset.name), key
        return self._hash

    def _chunks(self, images):
        if isinstance(images, np.ndarray) and images.ndim == 4:
            items = images
        elif isinstance(images, np.ndarray) or hasattr(images, "rgb"):
            items = [images]
        elif isinstance(images, Sequence) and not isinstance(images, (str, bytes)):
            items = images
            if len(items) == 0:
                raise InputError("empty list of images: pass at least one (H, W, 3) uint8 RGB image")
        else:
            raise InputTypeError(f"expected uint8 RGB images (array, list or objects with .rgb), got {type(images).__name__}")
        for i in range(0, len(items), self.batch_size):
            x = preprocess(items[i:i + self.batch_size], self.preset, device=self.device)
            if self.channels_last:
                x = x.contiguous(memory_format=torch.channels_last)
            yield x

    def score(self, images) -> np.ndarray:
        """Aesthetic scores, float32 (B,)."""
        out = []
        with torch.inference_mode():
            for x in self._chunks(images):
                out.append(self.model(x).float().cpu().numpy())
        return np.concatenate(out).astype(np.float32, copy=False)

    def score_and_features(self, images, layers: str = "multi") -> tuple[np.ndarray, np.ndarray]:
        """``(scores (B,), features (B, F))`` as float32 arrays, one forward pass per batch."""
        _check_layers(layers)
        scores, feats = [], []
        with torch.inference_mode():
            for x in self._chunks(images):
                s, f = self.model.score_and_features(x, layers)
                scores.append(s.float().cpu().numpy())
                feats.append(f.float().cpu().numpy())
        return (np.concatenate(scores).astype(np.float32, copy=False),
                np.concatenate(feats).astype(np.float32, copy=False))


# --- Benchmark -------------------------------------------------------------------------------
def bench_model(preset: str | ModelPreset = "cpu", batch: int = 8, seconds: float = 1.0,
                threads: int | None = None) -> dict:
    """ms per image of an eval-mode forward (scores and features), eager NCHW vs channels_last,
    measured in this process on random inputs: ``{eager,channels_last}_ms_per_image`` (median
    over calls) and ``..._min_ms_per_image`` (fastest call: the uncontended cost when other
    processes share the cores). ``threads`` sets ``torch.set_num_threads`` for the measurement
    (restored afterwards)."""
    p = get_preset(preset)
    old = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        model = make_model(p).eval()
        g = torch.Generator().manual_seed(0)
        x = torch.randn(batch, 3, p.input_size, p.input_size, generator=g)
        out = {"preset": p.name, "width": p.width, "input_size": p.input_size, "batch": batch,
               "threads": torch.get_num_threads()}
        for name, fmt in (("eager", torch.contiguous_format), ("channels_last", torch.channels_last)):
            m = model.to(memory_format=fmt)
            xi = x.contiguous(memory_format=fmt)
            with torch.inference_mode():
                for _ in range(2):
                    m.score_and_features(xi)
                n, t0 = 0, time.perf_counter()
                times = []
                while True:
                    t1 = time.perf_counter()
                    m.score_and_features(xi)
                    times.append(time.perf_counter() - t1)
                    n += 1
                    if time.perf_counter() - t0 >= seconds and n >= 3:
                        break
            out[f"{name}_ms_per_image"] = 1000 * float(np.median(times)) / batch
            out[f"{name}_min_ms_per_image"] = 1000 * float(np.min(times)) / batch
        return out
    finally:
        torch.set_num_threads(old)
