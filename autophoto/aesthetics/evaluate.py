"""Table I: how well an aesthetic model ranks views, crops and exposures (paper Sec. 7.1).

Metrics on held-out synthetic sets (apartments/test scenes only):

* ``cpc_crop_ranking``: crops of one wide image whose mean annotator scores differ by at
  least ``cpc_margin`` (1..5 scale) — share ranked in the right order;
* ``ava_cross_view``: views of the same genre (room type) whose mean votes differ by at
  least ``ava_margin`` (1..10 scale) — share ranked in the right order;
* ``exposure``: share of (view, view x4) and (view, view x0.5) comparisons where the
  well-exposed view scores higher;
* ``min_crop_mse``: mean squared score change under a minimal crop (1-5 px a side), raw
  and on z-scored scores (scores divided by their standard deviation over the set);
* ``spearman``: rank correlation with the noiseless simulated rater.

And on the *furnished* subset (views whose furniture share is >= 0.15, where "is there
furniture" no longer explains the score): Spearman with the rater, and accuracy on
within-scene pairs whose noiseless scores differ by only 0.3-1.0.

A pixel-statistics baseline (degree-2 ridge regression on global pixel statistics, fitted
on the training set) is reported beside the learned models as the control to beat.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..constants import EXPOSURE_OVER, EXPOSURE_UNDER
from ..errors import InputError
from .data import AVADataset, CPCDataset
from .datagen import read_sidecar
from .losses import exposure, minimal_crop
from .rater import (
    FURNISHED_SHARE,
    PixelBaseline,
    pair_accuracy,
    pixel_statistics,
    small_margin_pairs,
    spearman,
)

AVA_MARGIN = 0.5  # cross-view pairs: mean votes (1..10) at least this far apart
CPC_MARGIN = 0.5  # crop pairs: mean annotator scores (1..5) at least this far apart
SMALL_MARGIN = (0.3, 1.0)  # furnished-subset pairs: noiseless scores this far apart

ScoreFn = Callable[[list], np.ndarray]


@dataclass
class HeldOut:
    """A held-out evaluation set for Table I: an AVA-like set with its sidecar (the rater's noiseless scores
    and terms), a CPC-like set, and the AVA-like images."""
    ava: AVADataset
    ava_side: list  # sidecar records aligned with ava.records
    cpc: CPCDataset
    images: list  # AVA-like images (uint8), aligned with ava.records

    @property
    def noiseless(self) -> np.ndarray:
        return np.array([s["score"] for s in self.ava_side])

    @property
    def furnished(self) -> np.ndarray:
        return np.array([s["subject_share"] for s in self.ava_side]) >= FURNISHED_SHARE

    @property
    def scene(self) -> np.ndarray:
        return np.array([s["scene_seed"] for s in self.ava_side])


def load_heldout(ava_dir, cpc_dir) -> HeldOut:
    ava = AVADataset(ava_dir, margin=AVA_MARGIN)
    side = {s["image_id"]: s for s in read_sidecar(ava_dir)}
    try:
        aligned = [side[r.image_id] for r in ava.records]
    except KeyError as e:
        raise InputError(f"{ava_dir}/views.jsonl has no record for image {e}; regenerate the set") from None
    cpc = CPCDataset(cpc_dir, margin=CPC_MARGIN)
    images = [ava.image(i) for i in range(len(ava))]
    return HeldOut(ava, aligned, cpc, images)


def model_score_fn(weights_or_model, device=None, batch_size: int = 128) -> ScoreFn:
    from .model import AestheticNet, Scorer, load_weights

    model = weights_or_model if isinstance(weights_or_model, AestheticNet) else load_weights(weights_or_model)
    scorer = Scorer(model, device=device, batch_size=batch_size)
    return lambda images: np.asarray(scorer.score(list(images)), dtype=np.float64)


def shift_sensitivity(weights_or_model, images, max_shift: int = 8, blur: bool = True) -> np.ndarray:
    """Mean absolute score change when the frame slides sideways by 0..``max_shift`` px: for each
    image (H x W x 3 uint8, at least the model's input size plus ``max_shift`` wide), the
    model's input-sized window at offset ``s`` against the one at offset 0. ``blur=False``
    scores with :func:`~autophoto.aesthetics.model.without_blur` (the same weights, plain
    subsampling). Returns an array of ``max_shift + 1`` values (the first is 0)."""
    from .model import AestheticNet, load_weights, without_blur

    model = weights_or_model if isinstance(weights_or_model, AestheticNet) else load_weights(weights_or_model)
    if model.preset is None:
        raise InputError("the model has no preset, so its input size is unknown: load it with load_weights")
    if not blur:
        model = without_blur(model)
    size = int(model.preset.input_size)
    imgs = [np.asarray(im) for im in images]
    if not imgs:
        raise InputError("no images to measure shift sensitivity on")
    if int(max_shift) < 1:
        raise InputError(f"max_shift must be >= 1, got {max_shift!r}")
    for im in imgs:
        if im.shape[0] < size or im.shape[1] < size + max_shift:
            raise InputError(f"an image of {im.shape[1]}x{im.shape[0]} px cannot hold a {size} px window shifted "
                             f"by {max_shift} px: render at least {size + max_shift}x{size}")
    score = model_score_fn(model)
    windows = [im[:size, s:s + size] for s in range(max_shift + 1) for im in imgs]
    sc = score(windows).reshape(max_shift + 1, len(imgs))
    return np.abs(sc - sc[0]).mean(axis=1)


def pixel_baseline_fn(train_ava_dir) -> ScoreFn:
    """Fit the pixel-statistics baseline on a training AVA-like set (mean votes)."""
    ava = AVADataset(train_ava_dir, margin=AVA_MARGIN)
    x = np.stack([pixel_statistics(ava.image(i)) for i in range(len(ava))])
    pb = PixelBaseline().fit(x, ava.means)
    return lambda images: pb.predict(np.stack([pixel_statistics(im) for im in images]))


def _pairs_by_margin(values, groups, margin, rng, max_pairs):
    v, g = np.asarray(values), np.asarray(groups)
    out = []
    for grp in np.unique(g):
        idx = np.flatnonzero(g == grp)
        i, j = np.triu_indices(len(idx), 1)
        sel = np.abs(v[idx[i]] - v[idx[j]]) >= margin
        out.append(np.stack([idx[i[sel]], idx[j[sel]]], axis=1))
    pairs = np.concatenate(out) if out else np.zeros((0, 2), dtype=np.int64)
    if len(pairs) > max_pairs:
        pairs = pairs[np.sort(rng.choice(len(pairs), max_pairs, replace=False))]
    return pairs


def table1(score_fn: ScoreFn, held: HeldOut, seed: int = 0, max_pairs: int = 20000) -> dict:
    """All Table I metrics of one scorer on the held-out sets."""
    rng = np.random.default_rng(seed)
    imgs = held.images
    phi = score_fn(imgs)
    out = {"n_views": len(imgs)}
    # cross-view ranking within genre
    pairs = _pairs_by_margin(held.ava.means, held.ava.genres, AVA_MARGIN, rng, max_pairs)
    out["ava_cross_view"] = pair_accuracy(phi, held.ava.means, pairs)
    out["ava_pairs"] = int(len(pairs))
    # exposure
    over = score_fn([exposure(im, EXPOSURE_OVER) for im in imgs])
    under = score_fn([exposure(im, EXPOSURE_UNDER) for im in imgs])
    out["exposure"] = float(np.mean(np.concatenate([phi > over, phi > under])))
    out["exposure_over"] = float(np.mean(phi > over))
    out["exposure_under"] = float(np.mean(phi > under))
    # minimal crops
    crops = [minimal_crop(im, rng) for im in imgs]
    phic = score_fn(crops)
    mse = float(np.mean((phi - phic) ** 2))
    sd = float(np.std(phi)) or 1.0
    out["min_crop_mse"] = mse
    out["min_crop_mse_z"] = mse / sd**2
    # agreement with the noiseless rater
    out["spearman"] = spearman(phi, held.noiseless)
    fm = held.furnished
    out["furnished_n"] = int(fm.sum())
    out["furnished_spearman"] = spearman(phi[fm], held.noiseless[fm])
    sp = small_margin_pairs(held.noiseless, held.scene, *SMALL_MARGIN, mask=fm, max_pairs=max_pairs, rng=rng)
    out["furnished_small_margin_acc"] = pair_accuracy(phi, held.noiseless, sp)
    out["furnished_pairs"] = int(len(sp))
    # CPC crop ranking
    correct, total = 0.0, 0
    for i, rec in enumerate(held.cpc.records):
        m = rec.mean
        ii, jj = np.triu_indices(len(m), 1)
        sel = np.abs(m[ii] - m[jj]) >= CPC_MARGIN
        if not sel.any():
            continue
        s = score_fn([held.cpc.crop(i, k) for k in range(len(m))])
        a, b = ii[sel], jj[sel]
        dp, dm = np.sign(s[a] - s[b]), np.sign(m[a] - m[b])
        correct += float(np.where(dp == 0, 0.5, dp == dm).sum())
        total += int(sel.sum())
    out["cpc_crop_ranking"] = correct / total if total else float("nan")
    out["cpc_pairs"] = total
    return out


ROWS = (
    ("cpc_crop_ranking", "CPC-like crop ranking accuracy", "pct"),
    ("ava_cross_view", f"AVA-like cross-view ranking accuracy (within genre, margin {AVA_MARGIN})", "pct"),
    ("exposure", "exposure ranking accuracy (x4 and x0.5)", "pct"),
    ("min_crop_mse", "minimal-crop score MSE", "f3"),
    ("min_crop_mse_z", "minimal-crop score MSE, z-scored", "f3"),
    ("spearman", "Spearman with the noiseless rater", "f3"),
    ("furnished_spearman", "furnished views: Spearman with the rater", "f3"),
    ("furnished_small_margin_acc", f"furnished views: within-scene pairs {SMALL_MARGIN[0]}-{SMALL_MARGIN[1]} apart",
     "pct"),
)


def format_table(results: dict[str, dict]) -> str:
    names = list(results)
    out = ["| metric | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for key, label, kind in ROWS:
        cells = []
        for n in names:
            v = results[n].get(key, float("nan"))
            cells.append(f"{100 * v:.1f} %" if kind == "pct" else f"{v:.3f}")
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(out)



def _spread(row: dict) -> float | None:
    """The standard deviation of a scorer's scores over the held-out views, from its two
    minimal-crop errors (``min_crop_mse_z`` is ``min_crop_mse`` over their variance)."""
    mse, z = row.get("min_crop_mse"), row.get("min_crop_mse_z")
    if mse is None or not z or not np.isfinite(mse) or not np.isfinite(z):
        return None
    return float(np.sqrt(mse / z))


def _compare(a: float, b: float, tie: float, better_high: bool = True) -> str:
    """'ties', 'beats' or 'trails': how ``a`` does against ``b`` (within ``tie`` a tie)."""
    if abs(a - b) < tie:
        return "ties"
    return "beats" if (a > b) == better_high else "trails"


def table1_reading(results: dict[str, dict], ours: str = "ours", ven: str = "VEN-like",
                   control: str = "pixel statistics", tie_points: float = 1.0) -> str:
    """What Table I's pixel-statistics control shows beside the two learned models, as markdown
    bullets built from the numbers of ``results`` (:func:`format_table`'s input): how it does
    against the VEN-like model on cross-view pairs (a tie when within ``tie_points`` points) and
    against ours on the minimal-crop error, raw and z-scored, with the spread of each scorer's
    scores, and how it does on the furnished views, where composition decides."""
    o, v, c = results[ours], results[ven], results[control]
    tie = tie_points / 100
    cv = _compare(c["ava_cross_view"], v["ava_cross_view"], tie)
    lines = [f"* **Cross-view.** The control {cv} the {ven} model ({100 * c['ava_cross_view']:.1f} % against "
             f"{100 * v['ava_cross_view']:.1f} %), and ours {_compare(o['ava_cross_view'], c['ava_cross_view'], tie)} "
             f"the control ({100 * o['ava_cross_view']:.1f} %)."]
    raw = "lower" if c["min_crop_mse"] < o["min_crop_mse"] else "not lower"
    z = "lower" if c["min_crop_mse_z"] < o["min_crop_mse_z"] else "higher"
    sd_c, sd_o = _spread(c), _spread(o)
    spread = ""
    if sd_c is not None and sd_o is not None:
        spread = (f" The control's scores spread {'less' if sd_c < sd_o else 'more'} than ours over these views "
                  f"(standard deviation {sd_c:.2f} against {sd_o:.2f}).")
    lines.append(f"* **Minimal crops.** The control's raw error is {raw} than ours ({c['min_crop_mse']:.3f} "
                 f"against {o['min_crop_mse']:.3f}); z-scored, it is {z} ({c['min_crop_mse_z']:.3f} against "
                 f"{o['min_crop_mse_z']:.3f}).{spread}")
    d_sp = o["furnished_spearman"] - c["furnished_spearman"]
    d_acc = 100 * (o["furnished_small_margin_acc"] - c["furnished_small_margin_acc"])
    lines.append(f"* **Furnished views.** Ours {'leads' if d_sp > 0 else 'trails'} the control by {abs(d_sp):.2f} in "
                 f"Spearman with the rater and {'leads' if d_acc > 0 else 'trails'} it by {abs(d_acc):.1f} points on "
                 f"the close within-scene pairs.")
    return "\n".join(lines)

def write_json(path, obj) -> Path:
    from .datagen import write_text_atomic

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(obj, indent=1, default=float) + "\n")
    return path
