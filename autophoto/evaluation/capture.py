"""The main job: one photographer in one scene, from one start pose, and its photographs.

``capture(family, seed, out)`` runs the agent (the shipped one by default) from a seeded start
pose of a scene and writes, in ``out``:

* ``initial.png`` and ``captured.png``: the first and the captured view, re-rendered sharp at
  ``photo_size`` (the agent itself sees ``size`` px);
* whatever ``pictures`` draws of the episode (a :class:`CaptureEpisode`):
  :func:`autophoto.viz.capture.capture` (what ``autophoto capture`` runs) passes the viz layer's
  ``filmstrip.png`` (every step), ``topdown.png`` (the floor plan with the path) and
  ``replay.html`` (a standalone meshcat replay), so that this layer imports no viz;
* ``result.json``: scores, tau, success, steps, the poses and actions, and the files written.

The set is written into a marked staging folder beside ``out``
(``.autophoto-staging-...NAME``, see :mod:`autophoto._io`) and moved in at the end, replacing the
previous set in two renames: a reader finds the old complete set or the new one, never pictures
of one run beside the result.json of another. A set is marked as autophoto's (``.autophoto.json``),
and only such a folder (or a new or empty one) is replaced. A killed run's staging folder is
deleted by the next capture into the same ``out`` (``autophoto._io.reclaim_stale``); nothing else
beside ``out`` is touched.
"""

from __future__ import annotations

import json
import shutil
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..agents.common import check_scorer
from ..constants import ACTION_NAMES, DEMO_FAMILY, DEMO_SEED, DEMO_START, MAX_EPISODE_ACTIONS, VIEW_BANK_SIZE
from ..errors import InputError
from ..paths import BANK_CACHE
from ..runtime import EnvBody, PolicyPhotographer, run

# every file a capture set may hold (the photographs, the viz layer's pictures, the result)
OUTPUTS = ("initial.png", "captured.png", "filmstrip.png", "topdown.png", "episode.mp4", "episode.gif", "replay.html",
           "result.json")


@dataclass(frozen=True)
class CaptureEpisode:
    """What a capture's ``pictures`` callback draws from: the scene and its navigator, the
    agent's name, the recorded ``steps`` (dicts: pose, action, score, collided), the ``views``
    the agent decided on and the env's final ``info``."""

    scene: object
    nav: object
    agent: str
    steps: list
    views: list
    info: dict

    @property
    def tau(self) -> float:
        return float(self.info["tau"])

    @property
    def poses(self) -> list:
        from ..world.navigation import Pose

        return [Pose(*s["pose"]) for s in self.steps]


#: ``pictures(stage folder, episode) -> {label: file name in the folder}``
Pictures = Callable[[Path, CaptureEpisode], Mapping[str, str]]
# EnvConfig settings a capture decides itself: its scene and mode 'eval'
CAPTURE_ENV_OWN = {"split": "give the scene with --family and --seed", "scenes": "give the scene with --family "
                     "and --seed", "mode": "a capture runs in mode 'eval' (the protocol's)"}


def _staging(out: Path) -> Path:
    """A fresh marked staging folder beside ``out``; refuses an ``out`` that is not a capture set
    autophoto made (the whole folder is replaced)."""
    from .._io import foreign_entries, is_marked, make_temp_dir, mark_folder, reclaim_stale

    real = out.resolve()
    if out.exists():
        if not out.is_dir():
            raise InputError(f"--out {out} is a file, not a folder; choose a folder for the capture set")
        other = foreign_entries(out)
        if other and not is_marked(out) and _legacy_set(out, other):
            mark_folder(out, "capture set")  # a set of an earlier autophoto, which did not mark its sets
        elif other and not is_marked(out):
            raise InputError(f"--out {out} holds files autophoto did not make ({', '.join(other[:5])}): a capture "
                             "replaces the whole folder, so choose a new or empty folder (or one of an earlier capture)")
        extra = [n for n in other if n not in OUTPUTS]
        if extra:
            raise InputError(f"--out {out} holds other files ({', '.join(extra[:5])}): a capture replaces "
                             "the whole folder, so choose a new or empty folder (or one of an earlier capture)")
    real.parent.mkdir(parents=True, exist_ok=True)
    reclaim_stale(real.parent, target=real.name)  # this set's own staging folders of killed runs, nothing else
    return make_temp_dir(real.parent, "staging", real.name, "capture set")


def _legacy_set(out: Path, names: list) -> bool:
    """Whether ``out`` (holding ``names``) is a capture set an earlier autophoto wrote: only a
    set's files, and its result.json one of a capture's."""
    try:
        res = json.loads((out / "result.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return (set(names) <= set(OUTPUTS) and isinstance(res, dict)
            and {"scene", "agent", "start", "captured", "tau", "trajectory", "files"} <= set(res))


def _move_in(stage: Path, out: Path) -> None:
    """Replace ``out`` by ``stage`` (old set renamed away, new one renamed in, old one deleted)."""
    from .._io import swap_in

    swap_in(stage, out.resolve())


def run_recorded(agent, env, seed: int | None = None) -> dict:
    """Run ``agent`` (a :class:`~autophoto.agents.ppo.PPOAgent`-like object with ``act``) for one
    episode of an already reset eval-mode ``env``, recording every step: the decisions come
    from a :class:`~autophoto.runtime.PolicyPhotographer` fed the env's frames
    (:class:`~autophoto.runtime.EnvBody`), as a robot's would. ``seed`` reseeds a sampling agent.
    Returns ``{"steps", "views", "info"}`` (views: the frames the agent decided on)."""
    body = EnvBody(env)
    n_actions = int(env.action_space.n)
    photographer = PolicyPhotographer(agent, env.scorer, features=_feature_mode(env), n_actions=n_actions)
    ep = run(photographer, body, max_actions=_max_actions(env), keep_frames=True, seed=seed)
    info = body.finish(ep.actions[-1])
    return {"steps": body.steps, "views": ep.frames, "info": info}


def _feature_mode(env) -> str:
    """'multi' or 'last': the features whose size the env's observations have."""
    dim = int(env.observation_space.shape[0])
    return "multi" if dim == int(env.scorer.model.feature_dim("multi")) else "last"


def _max_actions(env) -> int:
    cap = getattr(env, "max_actions", None)
    if cap is None:
        cap = getattr(getattr(env, "config", None), "max_actions", MAX_EPISODE_ACTIONS)
    return int(cap)


def env_config(family: str, seed: int, bank_cache=BANK_CACHE, size: int = 128, bank_size: int = VIEW_BANK_SIZE,
               env_kwargs: Mapping | None = None):
    """The :class:`~autophoto.env.config.EnvConfig` of a capture of scene ``family/seed``: mode
    'eval' (the protocol's), the view size, bank size and folder, and any other EnvConfig
    settings in ``env_kwargs`` (see :mod:`autophoto.env.settings`; the scene and mode are the
    capture's own)."""
    from ..env import settings
    from ..env.config import EnvConfig

    kw = dict(env_kwargs or {})
    for k in kw:
        if k in CAPTURE_ENV_OWN:
            raise settings.SettingError(f"env.{k}: {CAPTURE_ENV_OWN[k]}")
    base = EnvConfig(scenes=((family, int(seed)),), mode="eval", bank_cache=bank_cache, size=int(size),
                     bank_size=int(bank_size), progress=True)
    return settings.apply(base, kw)


def check_start_pose(family: str, seed: int, pose):
    """``pose`` (x, y, yaw) as a :class:`~autophoto.world.navigation.Pose`, or ValueError when it is
    not navigable in scene ``family/seed``: said by the scene's navigator (cheap),
    before any view bank is built."""
    from ..world.navigation import Navigator, Pose
    from ..world.scenes import make_scene

    p = pose if isinstance(pose, Pose) else Pose(*pose)
    scene = make_scene(family, int(seed))
    if not Navigator(scene).is_navigable(p.x, p.y):
        x0, y0, x1, y1 = scene.bounds
        raise InputError(f"start pose {p.x:g},{p.y:g},{p.yaw_deg} is not navigable in {scene.name} (its floor spans "
                         f"x {x0:g} to {x1:g} m, y {y0:g} to {y1:g} m, less walls and furniture); pick another "
                         "--pose, or --start N for one of the protocol's start states")
    return p


def capture(family: str = DEMO_FAMILY, seed: int = DEMO_SEED, out="out/capture", agent=None, start: int = DEMO_START,
            start_seed: int = 0, pose=None, scorer=None, bank_cache=BANK_CACHE, photo_size: int = 512,
            size: int = 128, bank_size: int = VIEW_BANK_SIZE, pictures: Pictures | None = None,
            env_kwargs: Mapping | None = None) -> dict:
    """Photograph scene ``family/seed`` from start ``start`` of the evaluation protocol's seeded
    start states (or from ``pose`` = (x, y, yaw)); returns the result dict (also result.json).
    ``pictures(stage, episode)`` draws more of the episode into the set (see
    :func:`autophoto.viz.capture.capture`, which passes the filmstrip, map and replay);
    ``env_kwargs``: other EnvConfig settings (:func:`env_config`). ``out`` is replaced as a whole
    at the end (see the module docstring)."""
    from .._io import reclaim_stale

    env_cfg = env_config(family, seed, bank_cache=bank_cache, size=size, bank_size=bank_size,
                         env_kwargs=env_kwargs)  # a bad setting fails now, before the staging folder
    if pose is not None:
        pose = check_start_pose(family, seed, pose)  # before the view bank is built
    out = Path(out)
    stage = _staging(out)
    if env_cfg.bank_cache:
        reclaim_stale(env_cfg.bank_cache)  # a killed run's half-written view banks
    try:
        result = _capture(out, stage, env_cfg, family=family, seed=seed, agent=agent, start=start,
                          start_seed=start_seed, pose=pose, scorer=scorer, photo_size=photo_size, pictures=pictures)
        _move_in(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return result


def _capture(out: Path, stage: Path, env_cfg, *, family, seed, agent, start, start_seed, pose, scorer, photo_size,
             pictures) -> dict:
    """:func:`capture`, writing every file into ``stage`` (the result names them in ``out``)."""
    from ..agents.ppo import load_agent
    from ..env.photo_env import AutoPhotoEnv, default_scorer
    from ..world.navigation import Pose
    from ..world.render import Renderer
    from .protocol import start_states

    agent = agent if agent is not None else load_agent()
    scorer = scorer if scorer is not None else default_scorer()
    check_scorer(agent, scorer)
    key = (family, int(seed))
    if pose is not None:
        st = {"scene": key, "pose": pose if isinstance(pose, Pose) else Pose(*pose)}
    else:
        if start < 0:
            raise InputError(f"start must be >= 0, got {start}")
        st = start_states(key, start + 1, seed=start_seed)[start]
    env = AutoPhotoEnv(env_cfg, scorer=scorer, start_states=[st])
    env.reset()
    if not env.nav.is_navigable(env.pose.x, env.pose.y):
        raise InputError(f"start pose {env.pose} is not navigable in {env.scene.name}; pick another --pose")
    # a sampling policy: the same scene and start give the same episode
    rec = run_recorded(agent, env, seed=zlib.crc32(repr((key, tuple(env.pose))).encode()))
    info, steps, views = rec["info"], rec["steps"], rec["views"]
    tau = float(info["tau"])
    poses = [Pose(*s["pose"]) for s in steps]
    with Renderer(env.scene, photo_size, photo_size) as r:
        initial, captured = r.render_rgb(poses[0]), r.render_rgb(poses[-1])
    _save_png(stage / "initial.png", initial)
    _save_png(stage / "captured.png", captured)
    files = {k: str(out / f"{k}.png") for k in ("initial", "captured")}
    if pictures is not None:
        ep = CaptureEpisode(scene=env.scene, nav=env.nav, agent=agent.name, steps=steps, views=list(views),
                            info=dict(info))
        for label, name in dict(pictures(stage, ep)).items():
            if Path(name).name != name or name not in OUTPUTS:
                raise ValueError(f"pictures wrote {name!r}: a capture set holds only {', '.join(OUTPUTS)}")
            files[label] = str(out / name)
    result = {"scene": env.scene.name, "agent": agent.name, "start": steps[0]["pose"], "captured": steps[-1]["pose"],
              "initial_score": steps[0]["score"], "final_score": float(info["final_score"]), "tau": tau,
              "success": bool(info["success"]), "better_than_init": bool(info["better_than_init"]),
              "steps": int(info["steps"]), "collisions": int(info["collisions"]),
              "forced_capture": bool(info.get("forced_capture")),
              "trajectory": [{k: v for k, v in s.items()} | {"action_name": None if s["action"] is None else
                              ACTION_NAMES[s["action"]]} for s in steps], "files": files}
    (stage / "result.json").write_text(json.dumps(result, indent=1))
    files["result"] = str(out / "result.json")
    env.close()
    return result


def representative_start(results: Mapping, method: str = "autophoto", family: str = "lofts") -> tuple[int, int]:
    """``(scene seed, start)`` of the episode of ``method`` in ``family`` (a Table II results dict)
    that shows what the method typically does, not its best: among its episodes whose success is
    the majority outcome of the family, the one whose score gain (final minus start score) is the
    median gain of those episodes; ties go to the fewest steps, then the lowest scene and start.
    ``make demo`` photographs from the start this picks in the shipped Table II."""
    recs = [r for r in results["episodes"][method] if r["family"] == family]
    if not recs:
        raise InputError(f"no episodes of {method!r} in {family!r} in these results")
    won = sum(bool(r["success"]) for r in recs)
    usual = [r for r in recs if bool(r["success"]) == (2 * won >= len(recs))]
    gains = sorted(float(r["final_score"]) - float(r["start_score"]) for r in usual)
    median = gains[(len(gains) - 1) // 2]
    best = min(usual, key=lambda r: (abs(float(r["final_score"]) - float(r["start_score"]) - median), int(r["steps"]),
                                     int(r["scene_seed"]), int(r["episode"])))
    return int(best["scene_seed"]), int(best["episode"])


def _save_png(path: Path, rgb: np.ndarray) -> None:
    import cv2

    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[..., ::-1])):
        raise OSError(f"could not write {path}")


__all__ = ["capture", "check_start_pose", "run_recorded", "representative_start"]
