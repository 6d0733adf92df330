"""View banks and the local threshold tau (paper Sec. 6.2; REFERENCE.md "Reward").

A *view bank* holds N random navigable poses of one scene (paper: N = 2000) and their
scores under one scorer. The success threshold of an episode is

    tau = mu + sigma   of the scores of the local region of the START position,

with sigma the population standard deviation and the local region the K = 100 nearest
bank samples by position (paper, ``rule='knn'``), or all samples within 2 m (the authors'
code, ``rule='radius'``). Banks are cached on disk keyed by the scene hash AND the scorer
hash, so a changed scene or scorer never reuses a stale bank, and written atomically.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._io import atomic_write, mark_folder
from ..constants import TAU_K, TAU_RADIUS_M, VIEW_BANK_SIZE
from ..errors import InputError, MissingFileError, ThresholdError  # noqa: F401 - re-exported

BANK_FORMAT = "autophoto-viewbank-v1"
MIN_RADIUS_SAMPLES = 10  # fewer samples than this within r: the radius rule is undefined


@dataclass
class ViewBank:
    """The view bank of a scene: N random navigable poses (x, y, yaw in degrees) and their aesthetic scores
    under one scorer, keyed by the scene's and the scorer's hashes; the local threshold tau is read from it
    (Sec. 6.2)."""
    scene: str  # e.g. 'apartments/1000'
    scene_hash: str
    scorer_hash: str
    poses: np.ndarray  # (N, 3) float: x, y, yaw_deg
    scores: np.ndarray  # (N,) float
    seed: int = 0

    def __post_init__(self):
        self.poses = np.asarray(self.poses, dtype=np.float64).reshape(-1, 3)
        self.scores = np.asarray(self.scores, dtype=np.float64).ravel()
        if len(self.poses) != len(self.scores):
            raise InputError(f"bank has {len(self.poses)} poses but {len(self.scores)} scores")
        if len(self.scores) == 0:
            raise InputError("a view bank needs at least one sample")
        if not np.all(np.isfinite(self.scores)):
            raise InputError("view bank scores must be finite")

    def __len__(self) -> int:
        return len(self.scores)

    @property
    def scene_mean(self) -> float:
        return float(self.scores.mean())

    @property
    def scene_std(self) -> float:
        return float(self.scores.std())  # population

    @property
    def scene_tau(self) -> float:
        """The scene-wide threshold: mean + std of the whole bank (tau with K = N), against
        which a capture is a good photo of the home, not only of where the agent started."""
        return self.scene_mean + self.scene_std

    def save(self, path) -> Path:
        path = Path(path)
        if not path.parent.exists():
            mark_folder(path.parent, "view-bank cache")  # a cache folder autophoto made (its own to reclaim in)
        meta = {"format": BANK_FORMAT, "scene": self.scene, "scene_hash": self.scene_hash,
                "scorer_hash": self.scorer_hash, "seed": int(self.seed)}
        return atomic_write(path, lambda f: np.savez(f, poses=self.poses, scores=self.scores,
                                                     meta=np.array(json.dumps(meta))))

    @classmethod
    def load(cls, path) -> ViewBank:
        path = Path(path)
        if not path.is_file():
            raise MissingFileError(f"{path}: no view bank here; build it with `autophoto bank build`")
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                poses, scores = z["poses"], z["scores"]
        except Exception as e:
            raise InputError(f"{path} is not a readable view bank ({type(e).__name__}: {e}); delete it and "
                             "rebuild with `autophoto bank build`") from None
        fmt = meta.get("format") if isinstance(meta, dict) else None
        if fmt != BANK_FORMAT:
            raise InputError(f"{path} is not an autophoto view bank (format {fmt!r}); rebuild it")
        try:
            return cls(meta["scene"], meta["scene_hash"], meta["scorer_hash"], poses, scores, meta.get("seed", 0))
        except KeyError as e:
            raise InputError(f"{path} is corrupt: its record lacks {e}; delete it and rebuild with "
                             "`autophoto bank build`") from None


def local_region(bank: ViewBank, x: float, y: float, rule: str = "knn", k: int = TAU_K,
                 r: float = TAU_RADIUS_M) -> np.ndarray:
    """Indices of the bank samples in the local region of position (x, y)."""
    d2 = (bank.poses[:, 0] - x) ** 2 + (bank.poses[:, 1] - y) ** 2
    if rule == "knn":
        if not isinstance(k, (int, np.integer)) or k < 2:
            raise InputError(f"k must be an integer >= 2, got {k!r}")
        if k > len(bank):
            raise ThresholdError(f"k = {k} nearest samples requested but the bank of {bank.scene} holds only "
                                 f"{len(bank)}; build a bigger bank or lower k")
        return np.argsort(d2, kind="stable")[:k]
    if rule == "radius":
        if not r > 0:
            raise InputError(f"radius must be > 0, got {r}")
        return np.flatnonzero(d2 <= r * r)
    raise InputError(f"unknown threshold rule {rule!r}; use 'knn' (paper) or 'radius' (authors' code)")


def threshold(bank: ViewBank, start_pose, rule: str = "knn", k: int = TAU_K, r: float = TAU_RADIUS_M,
              fallback: str | None = None, min_samples: int = MIN_RADIUS_SAMPLES) -> float:
    """tau = mean + population std of the local region of ``start_pose`` (Sec. 6.2).

    With ``rule='radius'`` and fewer than ``min_samples`` samples within ``r``, raises
    :class:`ThresholdError` — unless ``fallback='knn'``, which then uses the K nearest
    samples instead (explicitly, never a silent NaN)."""
    x, y = (start_pose.x, start_pose.y) if hasattr(start_pose, "x") else (start_pose[0], start_pose[1])
    idx = local_region(bank, float(x), float(y), rule, k, r)
    if rule == "radius" and len(idx) < min_samples:
        if fallback == "knn":
            idx = local_region(bank, float(x), float(y), "knn", min(k, len(bank)), r)
        elif fallback is not None:
            raise InputError(f"unknown fallback {fallback!r}; use None or 'knn'")
        else:
            raise ThresholdError(f"only {len(idx)} bank samples lie within {r} m of ({x:.2f}, {y:.2f}) in "
                                 f"{bank.scene} (need {min_samples}); use a bigger bank, a larger radius, or "
                                 "fallback='knn'")
    s = bank.scores[idx]
    return float(s.mean() + s.std())


def bank_file(cache_dir, scene, scorer_hash: str, n: int, seed: int) -> Path:
    key = hashlib.sha256(f"{scene.hash}:{scorer_hash}:{n}:{seed}".encode()).hexdigest()[:12]
    return Path(cache_dir) / f"{scene.family}-{scene.seed}-{key}.npz"


def build_bank(scene, score_fn: Callable[[list], np.ndarray], scorer_hash: str, n: int = VIEW_BANK_SIZE,
               seed: int = 0, size: int = 128, cache_dir=None, batch: int = 64, progress: bool = True,
               navigator=None) -> ViewBank:
    """Sample ``n`` navigable poses (seeded), render and score them in batches. With
    ``cache_dir``, reuse a bank of the same scene hash, scorer hash, n and seed."""
    from .._progress import tqdm
    from ..world.navigation import Navigator
    from ..world.render import Renderer

    if not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"n must be a positive integer, got {n!r}")
    path = bank_file(cache_dir, scene, scorer_hash, n, seed) if cache_dir is not None else None
    if path is not None and path.exists():
        bank = ViewBank.load(path)
        if bank.scene_hash == scene.hash and bank.scorer_hash == scorer_hash and len(bank) == n:
            return bank
    nav = navigator or Navigator(scene)
    rng = np.random.default_rng([seed, scene.seed])
    poses = [nav.sample_pose(rng) for _ in range(n)]
    scores = np.empty(n)
    with Renderer(scene, size, size) as r:
        for a in tqdm(range(0, n, batch), desc=f"bank {scene.name}", disable=not progress):
            imgs = [r.render_rgb(p) for p in poses[a : a + batch]]
            scores[a : a + len(imgs)] = np.asarray(score_fn(imgs), dtype=np.float64)
    bank = ViewBank(scene.name, scene.hash, scorer_hash, [tuple(p) for p in poses], scores, seed)
    if path is not None:
        bank.save(path)
    return bank


def beat_rate(bank: ViewBank, rule: str = "knn", k: int = TAU_K, r: float = TAU_RADIUS_M) -> float:
    """Share of the bank's own views that beat tau at their own position: what a Random
    policy that captures at once would score (paper: about 13 %)."""
    wins = [bank.scores[i] > threshold(bank, bank.poses[i], rule, k, r, fallback="knn") for i in range(len(bank))]
    return float(np.mean(wins))


def bank_rows(split: str, weights, n: int = VIEW_BANK_SIZE, cache_dir=None, max_scenes: int | None = None,
              progress: bool = True):
    """Build (or reuse from ``cache_dir``) the view bank of every scene of ``split`` (the first
    ``max_scenes``) with the aesthetic model ``weights``; yields, per scene, its name, views, the
    scene-wide mean and std and the share of its views that beat tau under each rule."""
    from ..aesthetics.model import Scorer, load_weights
    from ..world.scenes import make_scene, split_seeds

    family, seeds = split_seeds(split)
    seeds = seeds[:max_scenes] if max_scenes else seeds
    scorer = Scorer(load_weights(weights))
    for seed in seeds:
        bank = build_bank(make_scene(family, seed), scorer.score, scorer.hash, n=n, cache_dir=cache_dir,
                          progress=progress)
        k = min(TAU_K, len(bank))  # a bank smaller than the paper's K uses all its samples
        yield {"scene": bank.scene, "views": len(bank), "scene_mean": bank.scene_mean, "scene_std": bank.scene_std,
               "beat_knn": beat_rate(bank, k=k), "beat_radius": beat_rate(bank, rule="radius", k=k)}
