"""``autophoto bank build | levels``: view banks, local thresholds and score levels."""

import dataclasses
from typing import ClassVar

from ..paths import BANK_CACHE
from ._base import Command, Int, Many, Split, weights_of


@dataclasses.dataclass(frozen=True)
class Build(Command):
    """build (or reuse) the view banks of a split with the aesthetic model"""

    split: Split = "apartments/train"
    n: Int(2, 100_000) = 2000
    """views per scene (paper: 2000)"""
    cache: str = BANK_CACHE
    weights: str | None = None
    """aesthetic model; unset: the shipped model"""
    max_scenes: Int(1, none=True) = None
    quiet: bool = False

    OUTPUTS: ClassVar[dict] = {"cache": "dir"}

    def run(self) -> int:
        from ..env.threshold import bank_rows

        print("| scene | views | scene mean | scene std | beat tau (knn) | beat tau (radius 2 m) |\n"
              "|---|---|---|---|---|---|")
        for r in bank_rows(self.split, weights_of(self.weights), n=self.n, cache_dir=self.cache,
                           max_scenes=self.max_scenes, progress=not self.quiet):
            print(f"| {r['scene']} | {r['views']} | {r['scene_mean']:.3f} | {r['scene_std']:.3f} | "
                  f"{100 * r['beat_knn']:.1f} % | {100 * r['beat_radius']:.1f} % |", flush=True)
        return 0


@dataclasses.dataclass(frozen=True)
class Levels(Command):
    """score levels: mean score and mean tau per scene, grouped by family, mood..."""

    split: Many[tuple[Split, ...]]
    """a split (repeatable)"""
    n: Int(10, 100_000) = 500
    """views per scene (tau's K scales with it: 25 of 500 as 100 of 2000)"""
    cache: str = BANK_CACHE
    weights: str | None = None
    """aesthetic model; unset: the shipped model"""
    max_scenes: Int(1, none=True) = None
    by: Many[tuple[str, ...]] = ("split", "split+mood")
    """group by a row key or keys joined by + (repeatable)"""
    json: str | None = None
    quiet: bool = False

    OUTPUTS: ClassVar[dict] = {"cache": "dir", "json": "file"}

    def run(self) -> int:
        from ..aesthetics.model import Scorer, load_weights
        from ..env.levels import format_levels, score_levels, summarise_levels
        from ..runs import write_json
        from ..world.scenes import split_seeds

        scorer = Scorer(load_weights(weights_of(self.weights)))
        rows = []
        for split in self.split:
            family, seeds = split_seeds(split)
            seeds = seeds[: self.max_scenes] if self.max_scenes else seeds
            for r in score_levels([(family, s) for s in seeds], scorer, n=self.n, cache_dir=self.cache,
                                  progress=not self.quiet):
                rows.append({"split": split, **r})
        for by in self.by:
            print(format_levels(summarise_levels(rows, by=tuple(by.split("+")))) + "\n")
        if self.json:
            out = write_json(self.json, {"n": self.n, "weights": weights_of(self.weights), "rows": rows})
            print(f"json: {out.resolve()}")
        return 0
