"""Soak test of :class:`~autophoto.env.photo_env.AutoPhotoEnv`: many uniformly random actions on
many scenes, every invariant checked at every action.

Each scene gets its own environment (training mode: re-sampled starts, CAPTURE ends an episode,
truncation at 100 actions) and ``n_actions`` random actions; an ended episode is reset at once,
after checking that one more ``step`` is refused with ``ResetNeeded``. After every action:

* no exception, and a finite observation of the right shape, reward, score and tau;
* the camera is navigable (``Navigator.is_navigable``), at least the agent radius away from
  every wall and furniture footprint (``Navigator.clearance_at``) and inside a room
  (``Navigator.room_at``): never in an obstacle, never outside the walls;
* a collision leaves the pose unchanged; a move that does not collide translates by one step
  (0.25 m, on the 5 cm lattice) without turning; a turn keeps the position and turns by its angle.

Rendering and the CNN cost ~10 ms an action, which the geometric checks do not need: the first
``full_actions`` actions of each scene render and score their views with the real renderer and
scorer (the NaN checks on real observations), the rest use a cheap observation computed from the
pose (same env code, same navigator, same rewards and episode logic), so 10^4 actions on 100
scenes take minutes, not hours.

``python -m autophoto.env.soak --family lofts --seeds 50 --actions 10000`` prints the counts.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable

import numpy as np

from ..constants import (
    ACTION_TRANSLATION_M,
    ACTION_YAW_DEG,
    CAPTURE_ACTION,
    MAX_EPISODE_ACTIONS,
    POSITION_LATTICE_M,
)
from ..errors import InputError

FIRST_SEED = {"apartments": 0, "lofts": 2000}  # seeds=N: N seeds from here (the splits first)
MAX_PROBLEMS = 20  # descriptions kept (all violations are counted)
VIOLATIONS = ("non_finite", "not_navigable", "in_obstacle", "outside_walls", "collision_moved", "bad_move",
              "step_after_end")


def soak_seeds(family: str, seeds) -> list[int]:
    """``seeds``: an int N (N consecutive seeds of ``family`` from its first split seed) or seeds."""
    from ..world.scenes import FAMILIES

    if family not in FAMILIES:
        raise InputError(f"unknown scene family {family!r}; known families: {', '.join(FAMILIES)}")
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        if seeds < 1:
            raise InputError(f"seeds must be >= 1 (a count) or a list of seeds, got {seeds}")
        return list(range(FIRST_SEED[family], FIRST_SEED[family] + int(seeds)))
    out = [int(s) for s in seeds]
    if not out:
        raise InputError("no seeds to soak")
    return out


def pose_observation(dim: int):
    """A cheap stand-in for render + CNN: ``observe(pose) -> (phi, features, None)``, smooth in
    the pose, finite, deterministic."""
    def observe(pose):
        phi = math.sin(1.3 * pose.x) * math.cos(0.7 * pose.y) + 0.1 * math.cos(math.radians(pose.yaw_deg))
        return phi, np.full(dim, phi, dtype=np.float32), None
    return observe


class SoakObserver:
    """The soak's :class:`~autophoto.env.observe.Observer`: the real render + CNN
    (:class:`~autophoto.env.observe.ViewObserver`) until :meth:`go_cheap`, then
    :func:`pose_observation`."""

    def __init__(self):
        from .observe import ViewObserver

        self._real, self._cheap = ViewObserver(), None

    def go_cheap(self, dim: int) -> None:
        self._cheap = pose_observation(dim)

    def observe(self, env, pose):
        return self._real.observe(env, pose) if self._cheap is None else self._cheap(pose)

    def prefetch(self, env, poses) -> None:
        return None


class _Checker:
    """Counts and the first problems of one soak run."""

    def __init__(self):
        self.violations = dict.fromkeys(VIOLATIONS, 0)
        self.problems: list[str] = []

    def fail(self, kind: str, where: str, what: str) -> None:
        self.violations[kind] += 1
        if len(self.problems) < MAX_PROBLEMS:
            self.problems.append(f"{where}: {kind}: {what}")

    def finite(self, env, obs, info, where: str, reward: float = 0.0) -> None:
        shape = env.observation_space.shape
        vals = (reward, info["score"], info["tau"])
        if np.shape(obs) != shape or not np.all(np.isfinite(obs)) or not all(map(math.isfinite, vals)):
            self.fail("non_finite", where, f"obs shape {np.shape(obs)}, reward/score/tau {vals}")

    def pose(self, nav, pose, where: str) -> None:
        if not nav.is_navigable(pose.x, pose.y):
            self.fail("not_navigable", where, f"{pose}")
        if nav.clearance_at(pose.x, pose.y) < nav.radius - 1e-9:
            self.fail("in_obstacle", where, f"{pose} is {nav.clearance_at(pose.x, pose.y):.3f} m from an obstacle")
        if nav.room_at(pose.x, pose.y) is None:
            self.fail("outside_walls", where, f"{pose}")

    def move(self, before, after, action: int, collided: bool, where: str) -> None:
        if collided:
            if after != before:
                self.fail("collision_moved", where, f"action {action} collided but {before} -> {after}")
            return
        step, turn = ACTION_TRANSLATION_M[action], ACTION_YAW_DEG[action]
        moved = math.hypot(after.x - before.x, after.y - before.y)
        if step:
            ok = abs(moved - abs(step)) <= POSITION_LATTICE_M and after.yaw_deg == before.yaw_deg
        else:
            ok = moved == 0 and after.yaw_deg == (before.yaw_deg + turn) % 360
        if not ok:
            self.fail("bad_move", where, f"action {action}: {before} -> {after}")


def _soak_scene(key, n_actions: int, seed: int, full_actions: int, env_kw: dict, chk: _Checker,
                counts: dict) -> None:
    from gymnasium.error import ResetNeeded

    from ..world.scenes import FAMILIES
    from .photo_env import AutoPhotoEnv

    family, s = key
    rng = np.random.default_rng([int(seed), FAMILIES.index(family), int(s)])
    observer = SoakObserver()
    env = AutoPhotoEnv(scenes=[key], bank_cache=None, observer=observer, **env_kw)
    name = f"{family}/{s}"
    try:
        obs, info = env.reset(seed=int(rng.integers(0, 2**31 - 1)))
        chk.finite(env, obs, info, f"{name} reset")
        chk.pose(env.nav, env.pose, f"{name} reset")
        for i in range(n_actions):
            if i == full_actions:
                observer.go_cheap(env.observation_space.shape[0])
            a = int(rng.integers(0, env.action_space.n))
            where = f"{name} action {i} ({a})"
            before, hits = env.pose, env.collisions
            try:
                obs, r, term, trunc, info = env.step(a)
            except Exception as e:
                raise RuntimeError(f"soak {where} from {before} raised {type(e).__name__}: {e}") from e
            collided = env.collisions > hits
            counts["actions"] += 1
            counts["full_actions"] += int(i < full_actions)
            counts["collisions"] += int(collided)
            counts["captures"] += int(a == CAPTURE_ACTION)
            chk.finite(env, obs, info, where, float(r))
            chk.pose(env.nav, env.pose, where)
            chk.move(before, env.pose, CAPTURE_ACTION if term else a, collided, where)
            if term or trunc:
                counts["episodes"] += 1
                counts["truncations"] += int(trunc)
                try:
                    env.step(a)
                    chk.fail("step_after_end", where, "step() after the episode ended was accepted")
                except ResetNeeded:
                    pass
                obs, info = env.reset()
                chk.finite(env, obs, info, f"{where} reset")
                chk.pose(env.nav, env.pose, f"{where} reset")
    finally:
        env.close()


def soak(family: str = "apartments", seeds=50, n_actions: int = 10_000, seed: int = 0, full_actions: int = 100,
         scorer=None, size: int = 32, bank_size: int = 50, mode: str = "train",
         max_actions: int = MAX_EPISODE_ACTIONS, progress: bool = False) -> dict:
    """Soak ``family``'s scenes (``seeds``: a count or seeds, see :func:`soak_seeds`) with
    ``n_actions`` uniformly random actions each (drawn from ``seed``); the first ``full_actions``
    of each scene render and score with ``scorer`` (default: the shipped model) at ``size`` px.
    ``mode`` and ``max_actions`` go to the env (a uniformly random policy captures after 9
    actions on average, so a smaller ``max_actions`` exercises truncation).

    Returns ``{"family", "seeds", "scenes", "actions", "full_actions", "collisions", "captures",
    "episodes", "truncations", "violations": {kind: count}, "problems": [first descriptions],
    "seconds"}``; a crash raises ``RuntimeError`` naming the scene, action and pose."""
    from .._progress import tqdm
    from .photo_env import default_scorer

    for n, v in (("n_actions", n_actions), ("full_actions", full_actions), ("bank_size", bank_size)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < (1 if n != "full_actions" else 0):
            raise InputError(f"{n} must be an integer >= {1 if n != 'full_actions' else 0}, got {v!r}")
    seed_list = soak_seeds(family, seeds)
    scorer = scorer if scorer is not None else default_scorer()
    env_kw = dict(scorer=scorer, size=size, bank_size=bank_size, mode=mode, max_actions=max_actions)
    counts = dict.fromkeys(("actions", "full_actions", "collisions", "captures", "episodes", "truncations"), 0)
    chk = _Checker()
    t0 = time.perf_counter()
    for s in tqdm(seed_list, desc=f"soak {family}", disable=not progress):
        _soak_scene((family, s), int(n_actions), int(seed), int(full_actions), env_kw, chk, counts)
    return {"family": family, "seeds": seed_list, "scenes": len(seed_list), **counts,
            "violations": chk.violations, "problems": chk.problems, "seconds": time.perf_counter() - t0}


def format_soak(res: dict) -> str:
    bad = sum(res["violations"].values())
    lines = [f"soak {res['family']}: {res['scenes']} scenes, {res['actions']} random actions "
             f"({res['full_actions']} rendered and scored), {res['episodes']} episodes "
             f"({res['truncations']} truncated), {res['collisions']} collisions, {res['seconds']:.0f} s",
             f"violations: {bad}" + ("" if not bad else " " + str({k: v for k, v in res["violations"].items() if v}))]
    lines += [f"  {p}" for p in res["problems"]]
    return "\n".join(lines)


def main(argv: Iterable[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m autophoto.env.soak", description=__doc__.splitlines()[0])
    ap.add_argument("--family", default="apartments")
    ap.add_argument("--seeds", default="50", help="a count N (N seeds from the family's first) or A-B / A,B,C")
    ap.add_argument("--actions", type=int, default=10_000, help="random actions per scene")
    ap.add_argument("--full-actions", type=int, default=100, help="of them rendered and scored, per scene")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    args = ap.parse_args(None if argv is None else list(argv))
    if args.threads is not None:
        import torch

        torch.set_num_threads(args.threads)
    from ..world.scenes import parse_seeds

    seeds = int(args.seeds) if args.seeds.isdigit() else parse_seeds(args.seeds)
    res = soak(args.family, seeds, args.actions, args.seed, args.full_actions, progress=True)
    print(format_soak(res))
    return 1 if sum(res["violations"].values()) else 0


if __name__ == "__main__":
    raise SystemExit(main())
