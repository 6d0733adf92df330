"""``BatchedAutoPhotoVecEnv``: N AutoPhoto environments stepped together, one CNN forward per step.

The single-environment reference (:class:`~autophoto.env.photo_env.AutoPhotoEnv`) renders and
scores its view with a batch of one. Here N sub-environments (plain ``AutoPhotoEnv`` objects that
share ONE scorer and ONE zeta counter) apply their actions, the N new views are rendered and
scored *and* featurised in one batched ``scorer.score_and_features`` call, and each
environment's reward and termination are computed exactly as ``AutoPhotoEnv.step`` does, in
environment order (so the shared zeta advances exactly as under ``DummyVecEnv``).

A pose-keyed LRU cache of ``(score, features)``, keyed by ``(scene hash, pose.key, feature
mode)`` and shared across the N environments, skips the render and the forward pass of a view
seen before; a hit returns exactly the arrays a miss stored (float32 copies).

Seeding follows Stable-Baselines3: ``seed(s)`` seeds environment i with ``s + i`` at the next
``reset()``, so the batched env reproduces N single ``AutoPhotoEnv`` seeded ``s + i`` (with a
shared zeta ``Counter``, stepped in order ``0..N-1``).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from ..errors import InputError
from ..paths import BANK_CACHE
from ..world.navigation import check_action
from .config import EnvConfig
from .photo_env import AutoPhotoEnv, Counter, EnvClosedError, default_scorer

DEFAULT_CACHE_SIZE = 50_000



def check_actions(actions, spaces) -> list[int]:
    """One discrete action per environment (``spaces``: their action spaces), each checked, as a
    list of ints; ValueError naming the environment otherwise (before any environment steps)."""
    n = len(spaces)
    acts = np.asarray(actions)
    if acts.ndim == 0 or acts.shape[0] != n:
        raise InputError(f"expected {n} actions (one per environment), got "
                         f"{'a scalar' if acts.ndim == 0 else acts.shape[0]}")
    acts = acts.reshape(n, -1)
    if acts.shape[1] != 1:
        raise InputError(f"expected one discrete action per environment, got shape {np.shape(actions)}")
    checked = []
    for i, a in enumerate(acts[:, 0]):
        if isinstance(a, np.floating) and float(a).is_integer():
            a = int(a)
        try:
            a = check_action(a)
        except ValueError as e:
            raise InputError(f"environment {i}: {e}") from None
        if not spaces[i].contains(a):
            raise InputError(f"action {a} of environment {i} is outside its {spaces[i].n} actions")
        checked.append(a)
    return checked


def stack_views(images, mode: str | None = None):
    """N RGB views as one (N, H, W, 3) uint8 array (``mode='tiled'``: one tiled image), as SB3's
    ``VecEnv.render`` returns them."""
    if mode == "tiled":
        from stable_baselines3.common.vec_env.base_vec_env import tile_images

        return tile_images(images)
    return np.stack(images)

class ViewCache:
    """An LRU cache of ``(score, features)`` per ``(scene hash, pose key, feature mode)``."""

    def __init__(self, maxsize: int = DEFAULT_CACHE_SIZE):
        if isinstance(maxsize, bool) or not isinstance(maxsize, (int, np.integer)) or maxsize < 0:
            raise InputError(f"cache_size must be an integer >= 0 (0 disables the cache), got {maxsize!r}")
        self.maxsize = int(maxsize)
        self._d: OrderedDict = OrderedDict()
        self.hits = self.misses = 0

    @property
    def enabled(self) -> bool:
        return self.maxsize > 0

    def get(self, key):
        """``(score, features copy)`` or None (a miss, counted)."""
        if not self.enabled:
            return None
        v = self._d.get(key)
        if v is None:
            self.misses += 1
            return None
        self._d.move_to_end(key)
        self.hits += 1
        return v[0], v[1].copy()

    def put(self, key, score: float, feats: np.ndarray) -> None:
        if not self.enabled:
            return
        self._d[key] = (float(score), np.array(feats, dtype=np.float32, copy=True))
        self._d.move_to_end(key)
        while len(self._d) > self.maxsize:
            self._d.popitem(last=False)

    def clear(self) -> None:
        self._d.clear()
        self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._d)

    @property
    def hit_rate(self) -> float:
        n = self.hits + self.misses
        return self.hits / n if n else 0.0

    def info(self) -> dict:
        return {"hits": self.hits, "misses": self.misses, "hit_rate": self.hit_rate, "size": len(self._d),
                "maxsize": self.maxsize}


class BatchedObserver:
    """The vector env's :class:`~autophoto.env.observe.Observer`: views of several
    environments rendered and scored+featurised in ONE batched forward, through a shared
    :class:`ViewCache` (a hit returns ``rgb`` None: rendered lazily by ``env.render()``)."""

    def __init__(self, scorer, cache: ViewCache):
        self.scorer, self.cache = scorer, cache
        self.forward_calls = 0  # batched CNN calls made (steps, resets, prefetches)

    def observe(self, env, pose):
        return self.observe_many([(env, pose)])[0]

    def prefetch(self, env, poses) -> None:
        self.observe_many([(env, p) for p in poses])

    def observe_many(self, pairs: Sequence[tuple[AutoPhotoEnv, object]]):
        """``[(phi, features, rgb or None)]`` for ``(env, pose)`` pairs; cache misses are rendered
        and scored+featurised in ONE batched forward pass."""
        out: list = [None] * len(pairs)
        miss, keys, views = [], [], []
        for j, (env, pose) in enumerate(pairs):
            key = (env.scene.hash, pose.key, env.features)
            hit = self.cache.get(key)
            if hit is not None:
                out[j] = (hit[0], hit[1], None)
            else:
                miss.append(j)
                keys.append(key)
                views.append(env.renderer.render_rgb(pose))
        if miss:
            feats_mode = pairs[miss[0]][0].features
            s, f = self.scorer.score_and_features(views, layers=feats_mode)
            self.forward_calls += 1
            for n, j in enumerate(miss):
                phi, obs = float(s[n]), np.array(f[n], dtype=np.float32, copy=True)
                self.cache.put(keys[n], phi, obs)
                out[j] = (phi, obs, views[n])
        return out


class BatchedAutoPhotoVecEnv(VecEnv):
    """N AutoPhoto environments with one batched CNN forward per step (an SB3 ``VecEnv``).

    ``n_envs``: number of sub-environments; ``scorer``: shared by all (default: the shipped
    weights); ``cache_size``: LRU entries of the view cache (0 disables it); ``zeta``: the shared
    exploration counter (default: a new one); ``config``: the sub-environments'
    :class:`~autophoto.env.config.EnvConfig`; every other keyword goes to ``AutoPhotoEnv`` (an
    EnvConfig field overrides ``config``'s).
    """

    def __init__(self, n_envs: int, scorer=None, cache_size: int = DEFAULT_CACHE_SIZE, zeta: Counter | None = None,
                 config: EnvConfig | None = None, **env_kwargs):
        if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
            raise InputError(f"n_envs must be an integer >= 1, got {n_envs!r}")
        for k in ("zeta", "scorer"):
            env_kwargs.pop(k, None)
        if scorer is None:  # the shipped model
            scorer = default_scorer()
        self.scorer = scorer
        self.zeta = zeta if zeta is not None else Counter()
        self.cache = ViewCache(cache_size)
        # resets (start sampling), steps and peeks all go through the batched, cached observer
        self.observer = BatchedObserver(self.scorer, self.cache)
        self.envs = [AutoPhotoEnv(config, self.observer, scorer=self.scorer, zeta=self.zeta, **env_kwargs)
                     for _ in range(int(n_envs))]
        e0 = self.envs[0]
        super().__init__(int(n_envs), e0.observation_space, e0.action_space)
        self._actions = None

    @property
    def forward_calls(self) -> int:
        """Batched CNN calls made by this env (steps and resets)."""
        return self.observer.forward_calls

    # -- VecEnv API -----------------------------------------------------------------------------
    def reset(self):
        obs = np.zeros((self.num_envs,) + self.observation_space.shape, dtype=np.float32)
        for i, env in enumerate(self.envs):
            o, self.reset_infos[i] = env.reset(seed=self._seeds[i], options=self._options[i] or None)
            obs[i] = o
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions) -> None:
        checked = check_actions(actions, [env.action_space for env in self.envs])
        if any(env.closed for env in self.envs):
            raise EnvClosedError("this BatchedAutoPhotoVecEnv was closed (close() released its renderers); make a "
                                 "new one to go on")
        if any(env.scene is None for env in self.envs):
            raise RuntimeError("call reset() before step()")
        self._actions = checked

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        actions, self._actions = self._actions, None
        n = self.num_envs
        results: list = [None] * n
        moving, pairs = [], []
        # phase 1: captures finish at once; moves change the pose (collisions keep it)
        for i, (env, a) in enumerate(zip(self.envs, actions)):
            if env.capture_due(a):
                results[i] = env.finish_capture(a)
            else:
                new = env.apply_move(a)
                moving.append((i, new))
                pairs.append((env, new))
        # phase 2: one batched render+score+features of the moved views
        views = self.observer.observe_many(pairs) if pairs else []
        # phase 3: rewards and auto-reset, in environment order (zeta as under DummyVecEnv)
        view_of = {i: (new, v) for (i, new), v in zip(moving, views)}
        obs = np.zeros((n,) + self.observation_space.shape, dtype=np.float32)
        rews = np.zeros(n, dtype=np.float32)
        dones = np.zeros(n, dtype=bool)
        infos: list[dict] = [{} for _ in range(n)]
        for i, env in enumerate(self.envs):
            if results[i] is None:
                new, (phi, o, rgb) = view_of[i]
                results[i] = env.finish_move(new, phi, o, rgb)
            o, r, term, trunc, info = results[i]
            done = bool(term or trunc)
            if done:
                info["terminal_observation"] = o
                info["TimeLimit.truncated"] = bool(trunc and not term)
                o, self.reset_infos[i] = env.reset()
            obs[i], rews[i], dones[i], infos[i] = o, r, done, info
        return obs, rews, dones, infos

    def seed(self, seed: int | None = None):
        return super().seed(seed)

    def close(self) -> None:
        for env in self.envs:
            env.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [env.render() for env in self.envs]  # renders the views a cache hit skipped

    def render(self, mode: str | None = None):
        """The N current RGB views, (N, H, W, 3) uint8 (``mode='tiled'``: one tiled image)."""
        return stack_views(self.get_images(), mode)

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self.envs[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        for i in self._get_indices(indices):
            setattr(self.envs[i], attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        return [getattr(self.envs[i], method_name)(*method_args, **method_kwargs) for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        from stable_baselines3.common import env_util

        return [env_util.is_wrapped(self.envs[i], wrapper_class) for i in self._get_indices(indices)]

    def cache_info(self) -> dict:
        """``{'hits', 'misses', 'hit_rate', 'size', 'maxsize'}`` of the shared view cache."""
        return self.cache.info()


__all__ = ["BatchedAutoPhotoVecEnv", "BatchedObserver", "NaiveObserver", "ViewCache", "DEFAULT_CACHE_SIZE", "bench_env", "format_env_table"]


# --- Benchmark -------------------------------------------------------------------------------
class NaiveObserver:
    """The authors' loop as an observer: batch-1 forward, separate passes for the score and the
    features (the benchmark's baseline)."""

    def observe(self, env, pose):
        import torch

        from ..aesthetics.model import preprocess

        scorer = env.scorer
        rgb = env.renderer.render_rgb(pose)
        s = scorer.score([rgb])
        with torch.inference_mode():
            x = preprocess([rgb], scorer.preset, device=scorer.device)
            if scorer.channels_last:
                x = x.contiguous(memory_format=torch.channels_last)
            f = scorer.model.features(x, env.features).float().cpu().numpy()
        return float(s[0]), np.asarray(f[0], dtype=np.float32), rgb

    def prefetch(self, env, poses) -> None:
        return None


def bench_env(n_envs: int = 8, steps: int = 200, split: str = "apartments/train", n_scenes: int = 2,
              bank_size: int = 200, bank_cache=BANK_CACHE, size: int = 128, scorer=None, seed: int = 0,
              cache_size: int = DEFAULT_CACHE_SIZE) -> dict:
    """Env-steps/s of (a) the naive one-env-at-a-time loop, (b) the batched env without cache,
    (c) with cache, (d) the bare batched CNN forward on N pre-rendered views; plus the cache
    hit rate under a uniformly random policy. All four use the same scorer and actions."""
    import time

    from ..world.scenes import split_seeds

    if n_envs < 1 or steps < 1 or n_scenes < 1:
        raise InputError(f"n_envs, steps and n_scenes must be >= 1, got {n_envs}, {steps}, {n_scenes}")
    scorer = scorer if scorer is not None else default_scorer()
    family, seeds = split_seeds(split)
    scenes = [(family, s) for s in list(seeds)[:n_scenes]]
    kw = dict(scenes=scenes, bank_size=bank_size, bank_cache=bank_cache, size=size)
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 9, size=(steps, n_envs))
    rows = {}

    # (a) naive
    zeta = Counter()
    envs = [AutoPhotoEnv(scorer=scorer, zeta=zeta, observer=NaiveObserver(), **kw) for _ in range(n_envs)]
    for i, e in enumerate(envs):
        e.reset(seed=seed + i)  # builds / loads the banks outside the timing (the naive path: ~the same cost)
    t0 = time.perf_counter()
    for acts in actions:
        for e, a in zip(envs, acts):
            _, _, term, trunc, _ = e.step(int(a))
            if term or trunc:
                e.reset()
    rows["naive"] = steps * n_envs / (time.perf_counter() - t0)
    for e in envs:
        e.close()

    # (b), (c) batched
    hit_rate = 0.0
    for name, cs in (("batched", 0), ("cached", cache_size)):
        vec = BatchedAutoPhotoVecEnv(n_envs, scorer=scorer, cache_size=cs, **kw)
        vec.seed(seed)
        vec.reset()
        t0 = time.perf_counter()
        for acts in actions:
            vec.step(acts)
        rows[name] = steps * n_envs / (time.perf_counter() - t0)
        if cs:
            hit_rate = vec.cache_info()["hit_rate"]
        views = vec.render()
        vec.close()

    # (d) bare batched forward on the N last views
    layers = "multi"
    scorer.score_and_features(list(views), layers=layers)
    reps = max(steps // 4, 3)
    t0 = time.perf_counter()
    for _ in range(reps):
        scorer.score_and_features(list(views), layers=layers)
    rows["forward"] = reps * n_envs / (time.perf_counter() - t0)
    return {"rows": rows, "hit_rate": hit_rate, "n_envs": n_envs, "steps": steps, "size": size,
            "device": str(scorer.device)}


def format_env_table(res: dict) -> str:
    labels = {"naive": "(a) naive: one env at a time, batch-1, 2 passes, no cache",
              "batched": "(b) batched env, no cache",
              "cached": "(c) batched env + pose cache",
              "forward": "(d) bare batched CNN forward (pre-rendered)"}
    base = res["rows"]["naive"]
    lines = [f"AutoPhoto env throughput: {res['n_envs']} envs, {res['steps']} steps, {res['size']}px, "
             f"{res['device']}",
             f"{'configuration':60s} {'env-steps/s':>12s} {'vs naive':>9s}"]
    for k, label in labels.items():
        v = res["rows"][k]
        lines.append(f"{label:60s} {v:12.1f} {v / base:8.1f}x")
    lines.append(f"cache hit rate (random policy): {100 * res['hit_rate']:.1f}%")
    return "\n".join(lines)
