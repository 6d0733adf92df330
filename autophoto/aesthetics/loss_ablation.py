"""The aesthetics loss ablation: what each robustness term of eq. 3 buys (Sec. 5, 6.1).

Each variant trains the ``cpu`` model from scratch on the same training sets, with the same
seed and a common shorter budget (:data:`LOSS_ABLATION_ITERS`), changing only the loss weights
of :class:`~autophoto.aesthetics.train.TrainConfig` (``lam``, ``lam_sim``, ``lam_expo``), then
measures Table I on the same held-out sets (val: apartments/val; test: apartments/test; lofts:
lofts/test). A removed term has its weight set to 0 and the other weights kept, so the
variants differ in exactly one thing.

    autophoto aesthetics ablate-loss --out runs/loss-ablation [--only rank full] [--resume]

Writes ``out/<variant>/`` (a resumable training run each, weights kept there) and
``out/loss_ablation.json`` (written atomically after every variant, keeping the variants that
other processes of the same grid wrote: ``--only`` splits a grid across processes): the configuration, the
data, every variant's Table I per split and training curve, versions. The results are shipped
(:data:`SHIPPED_LOSS_ABLATION` and its card, by ``tools/ship_ablations.py loss``), not the weights.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..constants import AES_LAMBDA, AES_LAMBDA_EXPO, AES_LAMBDA_SIM
from ..errors import InputError
from ..paths import WEIGHTS_DIR

#: the common budget of every variant (the shipped model was fine-tuned for 1500 iterations; from
#: scratch 1500 iterations of the cpu recipe take ~18 min on our 2-core Intel CPU, 38 min on the
#: AMD one, measured with Table I on three splits: loss-ablation.gz)
LOSS_ABLATION_ITERS = 1500
#: Table I's splits, the held-out sets every variant is measured on
LOSS_ABLATION_SPLITS = ("val", "test", "lofts")
#: the shipped results of the grid (no weights): gzipped, with its card
#: ``loss-ablation.json`` (``tools/ship_ablations.py`` writes both)
SHIPPED_LOSS_ABLATION = WEIGHTS_DIR / "loss-ablation.gz"
#: the ``kind`` of a loss-ablation results file
LOSS_ABLATION_KIND = "aesthetics-loss-ablation"


@dataclass(frozen=True)
class LossVariant:
    """One row: its name, a label, and the loss weights of eq. 3 it uses."""

    name: str
    label: str
    lam: float = AES_LAMBDA
    lam_sim: float = AES_LAMBDA_SIM
    lam_expo: float = AES_LAMBDA_EXPO
    what: str = ""


#: rank only; each robustness term alone beside the ranking loss; the full loss; the full loss
#: with the ranking weight lambda lower and higher than the paper's 0.6
LOSS_VARIANTS: dict[str, LossVariant] = {v.name: v for v in (
    LossVariant("rank", "rank only", lam=1.0, what="both robustness terms (lambda = 1)"),
    LossVariant("rank+sim", "rank + sim", lam_expo=0.0, what="the exposure term"),
    LossVariant("rank+expo", "rank + expo", lam_sim=0.0, what="the minimal-crop similarity term"),
    LossVariant("full", "full loss (paper)", what="nothing"),
    LossVariant("full-lam0.3", "full, lambda 0.3", lam=0.3, what="half the ranking weight"),
    LossVariant("full-lam0.9", "full, lambda 0.9", lam=0.9, what="more ranking weight"),
)}


@dataclass(frozen=True)
class LossAblationConfig:
    """The grid: preset, common budget, seed, variants and held-out splits."""

    preset: str = "cpu"
    iterations: int = LOSS_ABLATION_ITERS
    seed: int = 0
    variants: tuple = tuple(LOSS_VARIANTS)
    splits: tuple = LOSS_ABLATION_SPLITS

    def __post_init__(self):
        from .recipe import heldout_names

        bad = [v for v in self.variants if v not in LOSS_VARIANTS]
        if bad:
            raise InputError(f"unknown loss variant(s) {', '.join(bad)}; known: {', '.join(LOSS_VARIANTS)}")
        if isinstance(self.iterations, bool) or not isinstance(self.iterations, int) or self.iterations < 1:
            raise InputError(f"iterations must be an integer >= 1, got {self.iterations!r}")
        for sp in self.splits:
            heldout_names(sp)

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["variants"], d["splits"] = list(self.variants), list(self.splits)
        return d


def train_config(cfg: LossAblationConfig, variant: str, quick: bool | None = None):
    """The :class:`~autophoto.aesthetics.train.TrainConfig` of one variant: the preset's recipe
    at the common budget and seed, with the variant's loss weights."""
    from .recipe import QUICK, recipe

    v = LOSS_VARIANTS[variant]
    t = recipe(cfg.preset, QUICK if quick is None else quick)["train"]
    return dataclasses.replace(t, iterations=int(cfg.iterations), seed=int(cfg.seed),
                               warmup=min(t.warmup, max(1, int(cfg.iterations) // 10)),
                               lam=v.lam, lam_sim=v.lam_sim, lam_expo=v.lam_expo)


def data_sets(cfg: LossAblationConfig, data_root, held_out: bool = True, progress: bool = True,
              quick: bool | None = None) -> dict:
    """Generate (or reuse) the sets the grid ``cfg`` needs under ``data_root``: the training sets
    and (``held_out``) the held-out sets of its splits (``ensure_sets``). Returns ``{set name:
    path}``. :func:`loss_ablation` makes them too; called first, it splits the data's cost from the
    training's."""
    from .recipe import QUICK, ensure_sets, heldout_names

    which = ("ava-train", "cpc-train") + (tuple(n for sp in cfg.splits for n in heldout_names(sp)) if held_out else ())
    return ensure_sets(data_root, cfg.preset, which, quick=QUICK if quick is None else quick, progress=progress)


def loss_ablation(cfg: LossAblationConfig, out, data_root=None, only: Sequence[str] | None = None,
                  resume: bool = False, progress: bool = True, quick: bool | None = None, device=None,
                  command: str | None = None) -> dict:
    """Train (or continue) every variant of ``cfg`` (``only``: some of them) into ``out/<variant>``
    and measure its Table I on ``cfg.splits``; returns and writes ``out/loss_ablation.json`` with
    every variant finished so far. A folder that holds a grid needs ``resume`` and the same
    configuration (differences named)."""
    from .._io import read_json, sha256_file
    from ..runs import RunDir
    from ..versions import versions
    from .data import AVADataset, CPCDataset
    from .recipe import QUICK, ensure_sets, evaluate_weights, recipe
    from .train import train, weights_file

    quick = QUICK if quick is None else quick
    only = list(only or [])
    bad = [v for v in only if v not in cfg.variants]
    if bad:
        raise InputError(f"--only {', '.join(bad)}: not in this grid's variants ({', '.join(cfg.variants)})")
    tcfgs = {v: train_config(cfg, v, quick) for v in cfg.variants}  # a bad preset fails here
    out = Path(out)
    data_root = Path(data_root) if data_root else out / "data"
    path = out / "loss_ablation.json"
    run = RunDir(out, cfg.to_json(), resume=resume, marks=(path.name,),
                 owned=(path.name, f".{path.name}.lock", "data", *cfg.variants), what="loss ablation",
                 must_resume=True)
    before = read_json(path, "record of a loss ablation") if run.resuming else {}
    if not isinstance(before, dict):
        raise InputError(f"{path} does not hold a loss-ablation record; pass --overwrite to start over")
    run.check_config(stored=before.get("config"), ignore=("variants",), made_with="another loss-ablation configuration")
    run.prepare()
    paths = ensure_sets(data_root, cfg.preset, ("ava-train", "cpc-train"), quick=quick, progress=progress)
    cpc = CPCDataset(paths["cpc-train"], cache_images=10**6)
    ava = AVADataset(paths["ava-train"], cache_images=10**6)
    results = {"kind": LOSS_ABLATION_KIND, "command": command or "", "config": cfg.to_json(),
               "citation": "AlZayer, Lin, Bala. AutoPhoto (IROS 2021), Sec. 5 eq. 3 and Sec. 6.1",
               "data": {"ava": ava.describe(), "cpc": cpc.describe(), "recipe_data": recipe(cfg.preset, quick)["data"]},
               "quick": bool(quick), "variants": dict(before.get("variants", {})), "versions": versions()}
    for name in cfg.variants:
        if only and name not in only:
            continue
        tcfg = tcfgs[name]
        sub = out / name
        weights = weights_file(tcfg, sub)
        if name in results["variants"] and weights.is_file():
            continue
        res = train(tcfg, cpc, ava, sub, resume=(sub / "checkpoint.pt").exists(), progress=progress, device=device)
        table = {sp: evaluate_weights({name: res.weights}, data_root, cfg.preset, quick=quick, pixel_baseline=False,
                                      progress=progress, split=sp)[name] for sp in cfg.splits}
        v = LOSS_VARIANTS[name]
        results["variants"][name] = {
            "label": v.label, "removes": v.what, "loss_weights": {"lam": v.lam, "lam_sim": v.lam_sim,
                                                                   "lam_expo": v.lam_expo},
            "table1": table, "final_loss": res.log[-1] if res.log else None,
            "learning_curve": res.log[:: max(1, len(res.log) // 100)], "train_wall_s": round(res.wall_s, 1),
            "weights_sha256": sha256_file(res.weights)}
        results = _write_merged(path, results)
    return _write_merged(path, results)  # also when every variant was done already


def _write_merged(path: Path, results: dict) -> dict:
    """Write ``results`` to ``path`` atomically, keeping the variants that another process of the
    same grid (``--only`` other variants, in parallel) has written there meanwhile; under a lock
    file beside it. Returns what was written."""
    import fcntl

    from ..runs import write_json

    with open(path.with_name(f".{path.name}.lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            disk = json.loads(path.read_text()) if path.is_file() else {}
        except (OSError, ValueError):
            disk = {}
        if isinstance(disk, dict) and disk.get("config") == results["config"]:
            results = {**results, "variants": {**disk.get("variants", {}), **results["variants"]}}
        write_json(path, results)
    return results


def load_loss_ablation(path=None) -> dict | None:
    """The shipped loss-ablation results (:data:`SHIPPED_LOSS_ABLATION`, checked against its card
    first), or those at ``path`` (a grid's ``loss_ablation.json``, or a shipped-style ``.gz``);
    None where there are none."""
    from ..cards import load_results_file

    d, path = load_results_file(path, SHIPPED_LOSS_ABLATION)
    if d is None:
        return None
    if not isinstance(d, dict) or d.get("kind") != LOSS_ABLATION_KIND:
        raise InputError(f"{path} is not a loss-ablation result (kind {LOSS_ABLATION_KIND!r}); write one with "
                         "`autophoto aesthetics ablate-loss`")
    return d


def loss_ablation_table(res, split: str = "test") -> dict:
    """``{variant label: Table I metrics}`` on held-out ``split``, in :data:`LOSS_VARIANTS` order
    (what :func:`autophoto.viz.aesthetics.table1_bars` and ``format_table`` draw)."""
    rows = {r["label"]: r["table1"][split] for r in
            (res["variants"][n] for n in LOSS_VARIANTS if n in res.get("variants", {})) if split in r["table1"]}
    if not rows:
        raise InputError(f"no finished variant with a Table I on {split!r} in these results")
    return rows


def loss_ablation_markdown(res, split: str = "test") -> str:
    """Table I on held-out ``split`` with one column a variant (the rows of
    :func:`autophoto.aesthetics.evaluate.format_table`)."""
    from .evaluate import format_table

    return format_table(loss_ablation_table(res, split))


def _diff_cell(a: float, b: float, n: int | None, scale: float = 100.0, digits: int = 1) -> str:
    """``a - b`` (scaled) with the standard error of a difference of two rates on ``n`` trials each."""
    d = scale * (a - b)
    if not n:
        return f"{d:+.{digits}f}"
    import math

    se = scale * math.sqrt(max(a * (1 - a), 0.0) / n + max(b * (1 - b), 0.0) / n)
    return f"{d:+.{digits}f} ± {se:.{digits}f}"


def loss_ablation_effects(res, baseline: str = "rank", splits: Sequence[str] | None = None) -> str:
    """What each variant buys over ``baseline`` (default: rank only), as a markdown table with one
    cell per held-out split (``val / test / lofts``): the exposure row and its harder half (the x4
    over-exposed copy), in points with the standard error of a difference of two rates; the
    minimal-crop MSE as a ratio to the baseline's; the furnished views' Spearman, as a difference.
    The errors treat the two models as independent, although they are measured on the same views:
    conservative."""
    variants = res.get("variants", {})
    if baseline not in variants:
        raise InputError(f"the baseline variant {baseline!r} is not finished in these results "
                         f"(finished: {', '.join(variants) or 'none'})")
    splits = [sp for sp in (splits or res.get("config", {}).get("splits", ())) if sp in variants[baseline]["table1"]]
    if not splits:
        raise InputError("no held-out split that the baseline was measured on")
    base = variants[baseline]["table1"]
    head = " / ".join(splits)
    lines = [f"| against {variants[baseline]['label']} (cells: {head}) | exposure (points) | x4 over-exposed copies "
             f"(points) | minimal-crop MSE (ratio) | furnished Spearman |",
             "|:---|:---:|:---:|:---:|:---:|"]
    for name in LOSS_VARIANTS:
        if name == baseline or name not in variants:
            continue
        t = variants[name]["table1"]
        cells = {k: [] for k in ("expo", "over", "mse", "rho")}
        for sp in splits:
            a, b = t.get(sp), base[sp]
            if a is None:
                for c in cells.values():
                    c.append("-")
                continue
            n = int(b.get("n_views", 0)) or None
            cells["expo"].append(_diff_cell(a["exposure"], b["exposure"], 2 * n if n else None))
            cells["over"].append(_diff_cell(a.get("exposure_over", float("nan")), b.get("exposure_over", float("nan")), n)
                                 if "exposure_over" in a and "exposure_over" in b else "-")
            cells["mse"].append(f"{a['min_crop_mse'] / b['min_crop_mse']:.2f}" if b.get("min_crop_mse") else "-")
            cells["rho"].append(f"{a['furnished_spearman'] - b['furnished_spearman']:+.3f}")
        lines.append(f"| {variants[name]['label']} | " + " | ".join(" / ".join(cells[k]) for k in cells) + " |")
    return "\n".join(lines)


__all__ = ["LOSS_ABLATION_ITERS", "LOSS_ABLATION_SPLITS", "LOSS_VARIANTS", "LossVariant", "LossAblationConfig",
           "train_config", "loss_ablation", "load_loss_ablation", "loss_ablation_table", "loss_ablation_markdown",
           "loss_ablation_effects", "SHIPPED_LOSS_ABLATION",
           "LOSS_ABLATION_KIND", "data_sets"]
