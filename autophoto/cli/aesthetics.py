"""``autophoto aesthetics train | ablate-loss | evaluate``: the aesthetic model."""

import dataclasses
from pathlib import Path
from typing import ClassVar, Literal

from ..aesthetics.loss_ablation import LOSS_ABLATION_ITERS
from ._base import Command, Float, Int, Seed, weights_of

#: the held-out splits (``aesthetics.recipe.HELDOUT_SPLITS``, which imports torch; a test checks they agree)
HELDOUT_CHOICES = ("val", "test", "lofts")


@dataclasses.dataclass(frozen=True)
class Train(Command):
    """generate the training sets, train ours and the VEN-like baseline"""

    out: str
    preset: Literal["cpu", "paper"] = "cpu"
    data: str | None = None
    """where the synthetic sets live; unset: OUT/data"""
    mode: Literal["both", "full", "ven"] = "both"
    iterations: Int(1, 10**8, none=True) = None
    """override the recipe's iteration count"""
    threads: Int(1, 1024, none=True) = None
    """torch CPU threads"""
    lr: Float(0.0, 1.0, none=True) = None
    """override the recipe's peak learning rate"""
    warmup: Int(0, 10**8, none=True) = None
    """override the recipe's warm-up iterations"""
    init: str | None = None
    """start from this saved model's weights (fine-tuning), e.g. autophoto/weights/aesthetic-cpu.pt"""
    resume: bool = False
    """continue from OUT/*/checkpoint.pt"""
    overwrite: bool = False
    """delete the run already in OUT and train afresh"""

    OUTPUTS: ClassVar[dict] = {"out": "dir", "data": "dir"}

    def run(self) -> int:
        from ..aesthetics.recipe import train_recipe

        res = train_recipe(self.preset, self.out, data_root=self.data, resume=self.resume,
                           modes=("full", "ven") if self.mode == "both" else (self.mode,), iterations=self.iterations,
                           threads=self.threads, overwrite=self.overwrite, lr=self.lr, warmup=self.warmup,
                           init=self.init)
        for mode, r in res.items():
            done = r.iterations >= (self.iterations or r.iterations) and r.weights.exists()
            print(f"{mode}: {r.iterations} iterations, {r.wall_s / 60:.1f} min, {'done' if done else 'interrupted'}: "
                  f"{r.weights.resolve()}")
        return 0


@dataclasses.dataclass(frozen=True)
class AblateLoss(Command):
    """the loss ablation: Table I of rank only, rank + sim, rank + expo, the full loss and two other lambdas"""

    out: str
    preset: Literal["cpu", "paper"] = "cpu"
    data: str | None = None
    """where the synthetic sets live; unset: OUT/data"""
    iterations: Int(1, 10**8) = LOSS_ABLATION_ITERS
    """every variant's budget"""
    seed: Seed = 0
    only: tuple[str, ...] | None = None
    """train these variants only"""
    resume: bool = False
    """continue the grid in OUT"""

    OUTPUTS: ClassVar[dict] = {"out": "dir", "data": "dir"}

    def run(self) -> int:
        from ..aesthetics.loss_ablation import LossAblationConfig, loss_ablation, loss_ablation_markdown

        cfg = LossAblationConfig(preset=self.preset, iterations=self.iterations, seed=self.seed)
        res = loss_ablation(cfg, self.out, data_root=self.data, only=self.only, resume=self.resume,
                            command=self.invocation())
        for split in cfg.splits:
            print(f"## Table I on {split}\n{loss_ablation_markdown(res, split)}\n")
        print(f"json: {(Path(self.out) / 'loss_ablation.json').resolve()}")
        return 0


@dataclasses.dataclass(frozen=True)
class Evaluate(Command):
    """Table I on held-out sets (apartments/val, apartments/test or lofts/test)"""

    weights: str | None = None
    """our model; unset: the shipped model"""
    ven: str | None = None
    """VEN-like baseline weights to compare against"""
    data: str = "runs/data"
    """where the held-out sets are (generated when missing)"""
    preset: Literal["cpu", "paper"] = "cpu"
    json: str | None = None
    no_pixel_baseline: bool = False
    split: Literal[HELDOUT_CHOICES] = "test"
    """val: apartments/val (make recipe choices here); test: apartments/test; lofts: lofts/test"""

    OUTPUTS: ClassVar[dict] = {"data": "dir", "json": "file"}

    def run(self) -> int:
        from ..aesthetics.evaluate import format_table, write_json
        from ..aesthetics.model import load_weights
        from ..aesthetics.recipe import evaluate_weights

        weights = {"ours": weights_of(self.weights)}
        if self.ven:
            weights = {"VEN-like": self.ven, **weights}
        for w in weights.values():  # a missing or corrupt file fails now, not after the held-out sets are made
            load_weights(w)
        res = evaluate_weights(weights, self.data, preset=self.preset, pixel_baseline=not self.no_pixel_baseline,
                               split=self.split)
        print(format_table(res))
        if self.json:
            print(f"json: {write_json(self.json, res).resolve()}")
        return 0
