"""The main job: one photographer in one scene, from one start pose, and every picture of it.

``capture(family, seed, out)`` runs the agent (the shipped one by default) from a seeded start
pose of a scene and writes, in ``out``:

* ``initial.png`` and ``captured.png``: the first and the captured view, re-rendered sharp at
  ``photo_size`` (the agent itself sees ``size`` px);
* ``filmstrip.png``: every step (evenly spaced ones, at most 32, for a long episode), with its
  action and score (and tau);
* ``topdown.png``: the floor plan with the path, start and capture marked;
* ``replay.html``: a standalone meshcat replay of the episode (offline, no external URL);
* ``result.json``: scores, tau, success, steps, the poses and actions.

The set is written into a staging folder beside ``out`` (``.NAME.staging-PID``) and moved in
at the end, replacing the previous set in two renames: a reader finds the old complete set or
the new one, never pictures of one run beside the result.json of another. A killed run's
staging folder is deleted by the next run (``autophoto._io.reclaim_stale``).
"""

from __future__ import annotations

import json
import os
import shutil
import zlib
from pathlib import Path

import numpy as np

from ..agents.common import check_scorer
from ..constants import ACTION_NAMES, MAX_EPISODE_ACTIONS, VIEW_BANK_SIZE
from ..paths import BANK_CACHE
from ..runtime import EnvBody, PolicyPhotographer, run

MAX_STRIP = 32  # frames in the filmstrip of a long episode
OUTPUTS = ("initial.png", "captured.png", "filmstrip.png", "topdown.png", "replay.html", "result.json")


def _staging(out: Path) -> Path:
    """A fresh staging folder beside ``out``; refuses an ``out`` that holds anything but a capture
    set (the whole folder is replaced)."""
    from .._io import reclaim_stale

    real = out.resolve()
    if out.exists():
        if not out.is_dir():
            raise ValueError(f"--out {out} is a file, not a folder; choose a folder for the capture set")
        other = sorted(p.name for p in out.iterdir() if p.name not in OUTPUTS and ".tmp" not in p.name)
        if other:
            raise ValueError(f"--out {out} holds other files ({', '.join(other[:5])}): a capture replaces "
                             "the whole folder, so choose a new or empty folder (or one of an earlier capture)")
    real.parent.mkdir(parents=True, exist_ok=True)
    reclaim_stale(real.parent)  # the staging folders of killed runs
    stage = real.parent / f".{real.name}.staging-{os.getpid()}"
    shutil.rmtree(stage, ignore_errors=True)
    stage.mkdir()
    return stage


def _move_in(stage: Path, out: Path) -> None:
    """Replace ``out`` by ``stage`` (old set renamed away, new one renamed in, old one deleted)."""
    real = out.resolve()
    if real.exists():
        old = real.parent / f".{real.name}.old-{os.getpid()}"
        shutil.rmtree(old, ignore_errors=True)
        os.replace(real, old)
        os.replace(stage, real)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(stage, real)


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


def capture(family: str = "lofts", seed: int = 2003, out="out/capture", agent=None, start: int = 0,
            start_seed: int = 0, pose=None, scorer=None, bank_cache=BANK_CACHE, photo_size: int = 512,
            size: int = 128, html: bool = True, bank_size: int = VIEW_BANK_SIZE) -> dict:
    """Photograph scene ``family/seed`` from start ``start`` of the evaluation protocol's seeded
    start states (or from ``pose`` = (x, y, yaw)); returns the result dict (also result.json).
    ``out`` is replaced as a whole at the end (see the module docstring)."""
    from .._io import reclaim_stale

    out = Path(out)
    stage = _staging(out)
    if bank_cache:
        reclaim_stale(bank_cache)  # a killed run's half-written view banks
    try:
        result = _capture(out, stage, family=family, seed=seed, agent=agent, start=start,
                          start_seed=start_seed, pose=pose, scorer=scorer, bank_cache=bank_cache,
                          photo_size=photo_size, size=size, html=html, bank_size=bank_size)
        _move_in(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return result


def _capture(out: Path, stage: Path, *, family, seed, agent, start, start_seed, pose, scorer, bank_cache,
             photo_size, size, html, bank_size) -> dict:
    """:func:`capture`, writing every file into ``stage`` (the result names them in ``out``)."""
    import matplotlib.pyplot as plt

    from ..agents.ppo import load_agent
    from ..env.photo_env import AutoPhotoEnv, default_scorer
    from ..viz.figures import filmstrip, save_figure, topdown_map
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
            raise ValueError(f"start must be >= 0, got {start}")
        st = start_states(key, start + 1, seed=start_seed)[start]
    env = AutoPhotoEnv(scenes=[key], mode="eval", scorer=scorer, bank_cache=bank_cache, size=size, bank_size=bank_size,
                       start_states=[st], progress=True)
    env.reset()
    if not env.nav.is_navigable(env.pose.x, env.pose.y):
        raise ValueError(f"start pose {env.pose} is not navigable in {env.scene.name}; pick another --pose")
    # a sampling policy: the same scene and start give the same episode
    rec = run_recorded(agent, env, seed=zlib.crc32(repr((key, tuple(env.pose))).encode()))
    info, steps, views = rec["info"], rec["steps"], rec["views"]
    tau = float(info["tau"])
    poses = [Pose(*s["pose"]) for s in steps]
    with Renderer(env.scene, photo_size, photo_size) as r:
        initial, captured = r.render_rgb(poses[0]), r.render_rgb(poses[-1])
    _save_png(stage / "initial.png", initial)
    _save_png(stage / "captured.png", captured)
    caps = [f"start  {steps[0]['score']:.2f}"]
    for k, s in enumerate(steps[1:len(views)], 1):
        caps.append(f"{k}: {ACTION_NAMES[s['action']]}{' (blocked)' if s['collided'] else ''}  {s['score']:.2f}")
    strip_views = list(views) + [views[-1]]
    caps.append(f"CAPTURE  {info['final_score']:.2f} {'>' if info['success'] else '<='} tau {tau:.2f}")
    idx = list(range(len(strip_views)))
    if len(idx) > MAX_STRIP:  # a long episode: evenly spaced steps, always the start and the capture
        idx = sorted(set(np.linspace(0, len(idx) - 1, MAX_STRIP).round().astype(int).tolist()))
    shown = "every step" if len(idx) == len(strip_views) else f"{len(idx)} of {len(strip_views)} frames"
    title = (f"{agent.name} in {env.scene.name}: {len(steps) - 1} actions, "
             f"{'success' if info['success'] else 'no success'} ({shown})")
    save_figure(filmstrip([strip_views[i] for i in idx], [caps[i] for i in idx], ncols=min(8, len(idx)),
                          title=title), stage / "filmstrip.png")
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    topdown_map(env.scene, env.nav, path=poses, ax=ax, legend=True,
                title=f"{env.scene.name}: start {steps[0]['score']:.2f} -> captured {info['final_score']:.2f} "
                      f"(tau {tau:.2f})")
    save_figure(fig, stage / "topdown.png")
    files = {k: str(out / f"{k}.png") for k in ("initial", "captured", "filmstrip", "topdown")}
    if html:
        from ..viz import meshcat_viz as mv
        from ..viz.scene3d import show_scene

        with mv.open_visualizer() as session:
            show_scene(session.vis, env.scene)
            mv.show_trajectory(session.vis, poses, views=[views[-1]])
            mv.animate_trajectory(session.vis, poses, views=strip_views[: len(poses)], fps=2)
            mv.save_html(session.vis, stage / "replay.html")
            files["replay"] = str(out / "replay.html")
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


def _save_png(path: Path, rgb: np.ndarray) -> None:
    import cv2

    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[..., ::-1])):
        raise OSError(f"could not write {path}")


__all__ = ["capture", "run_recorded"]
