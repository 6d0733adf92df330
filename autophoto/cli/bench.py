"""``autophoto bench render | env | decide | train``: speed, as ratios against a baseline run in
the same process."""

import dataclasses
from typing import ClassVar

from ..paths import BANK_CACHE
from ._base import Command, Family, Float, ImageSide, Int, NEnvs, Seed


@dataclasses.dataclass(frozen=True)
class Render(Command):
    """frames/s of the renderer vs stock mujoco.Renderer quality"""

    family: Family = "apartments"
    seed: Seed = 1
    sizes: tuple[ImageSide, ...] = (128, 224)
    """view sides to measure, in pixels"""
    min_time: Float(0.01, 3600) = 2.0
    """seconds per measurement"""
    no_baseline: bool = False
    """skip the stock renderer"""

    def run(self) -> int:
        from ..bench import bench_render, format_render_table

        print(format_render_table(bench_render(self.family, self.seed, sizes=tuple(self.sizes),
                                               min_time=self.min_time, baseline=not self.no_baseline)))
        return 0


@dataclasses.dataclass(frozen=True)
class Env(Command):
    """env-steps/s: naive loop vs batched env (no cache / cache) vs bare CNN forward"""

    n_envs: NEnvs = 8
    steps: Int(1, 10**6) = 200
    """vector steps per configuration"""
    split: str = "apartments/train"
    n_scenes: Int(1, 1000) = 2
    """first scenes of the split to use"""
    bank_size: Int(2, 100_000) = 200
    bank_cache: str = BANK_CACHE
    size: ImageSide = 128
    """rendered view size in pixels"""
    cache_size: Int(0, 10**7) = 50_000
    seed: Seed = 0

    OUTPUTS: ClassVar[dict] = {"bank_cache": "dir"}

    def run(self) -> int:
        from ..env import photo_env
        from ..env.vector import bench_env, format_env_table

        print(format_env_table(bench_env(n_envs=self.n_envs, steps=self.steps, split=self.split,
                                         n_scenes=self.n_scenes, bank_size=self.bank_size, bank_cache=self.bank_cache,
                                         size=self.size, scorer=photo_env.default_scorer(), seed=self.seed,
                                         cache_size=self.cache_size)))
        return 0


@dataclasses.dataclass(frozen=True)
class Decide(Command):
    """ms per decision (frame -> action, batch 1) vs the env's step path"""

    family: Family = "apartments"
    seed: Seed = 1
    frames: Int(1, 1000) = 16
    threads: Int(1, 256) = 1
    """torch threads"""
    min_time: Float(0.01, 3600) = 2.0
    """seconds per measurement"""

    def run(self) -> int:
        from ..bench import bench_decide, format_decide

        print(format_decide(bench_decide(self.family, self.seed, n_frames=self.frames, min_time=self.min_time,
                                         threads=self.threads)))
        return 0


@dataclasses.dataclass(frozen=True)
class Train(Command):
    """training steps/s of the cpu recipe: one process with every thread vs W concurrent processes.

    `--layouts 1 2` compares worker counts (how to run a grid's points), the first the
    baseline; `--env-workers 1 2` instead runs ONE run per count E, its environments over E env
    worker processes (`autophoto train --env-workers`); `--learner-only` measures the learner
    alone (environments that cost nothing), what env workers can at most bring a run to.
    """

    layouts: tuple[Int(1, 256), ...] = (1, 2)
    """worker counts to compare; the first is the baseline"""
    env_workers: tuple[Int(1, 256), ...] | None = None
    """instead: one run per count, its environments over that many env workers; the first is the baseline"""
    learner_only: bool = False
    """instead: steps/s of the learner alone"""
    steps: Int(2048, 10**7) = 6144
    """training steps per worker"""
    threads: Int(1, 256, none=True) = None
    """threads in all; unset: the cores"""
    n_scenes: Int(1, 1000) = 4
    """first training apartments to use"""
    bank_size: Int(2, 100_000) = 2000
    bank_cache: str = BANK_CACHE
    weights: str | None = None
    """aesthetic model; unset: the shipped model"""
    quiet: bool = False

    OUTPUTS: ClassVar[dict] = {"bank_cache": "dir"}

    def run(self) -> int:
        from ..bench import bench_learner, bench_train, format_train
        from ..errors import InputError

        if self.learner_only and self.env_workers:
            raise InputError("--learner-only and --env-workers are two different measurements: give one")
        if self.learner_only:
            r = bench_learner(steps=self.steps, threads=self.threads)
            print(f"learner alone (the cpu recipe on environments that cost nothing, {r['threads']} torch "
                  f"thread(s)): {r['steps_per_s']:.1f} steps/s, {r['iteration_s']:.2f} s per iteration of "
                  f"{r['iteration_steps']} steps")
            return 0
        print(format_train(bench_train(tuple(self.layouts), steps=self.steps, threads=self.threads,
                                       n_scenes=self.n_scenes, bank_cache=self.bank_cache, bank_size=self.bank_size,
                                       weights=self.weights, progress=not self.quiet,
                                       env_workers=tuple(self.env_workers) if self.env_workers else None)))
        return 0
