"""The main job's pictures: the filmstrip of every step, the map with the path and a meshcat replay.

:func:`autophoto.evaluation.capture.capture` runs the episode and writes the photographs and
``result.json``; it draws nothing itself (evaluation imports no viz). :func:`draw_pictures` is its
``pictures`` callback, and :func:`capture` composes the two, as ``autophoto capture`` (``make
demo``) does. The pictures are drawn into the capture's staging folder, so a set is still
replaced whole or not at all.

* ``filmstrip.png``: every step (evenly spaced ones, at most :data:`MAX_STRIP`, for a long
  episode), with its action and score (and tau);
* ``topdown.png``: the floor plan with the path, start and capture marked;
* ``episode.mp4`` or ``episode.gif`` (``video=True``): the first-person video of every view the
  agent saw, each frame captioned with its step, action and score (:mod:`autophoto.viz.video`:
  H.264 MP4 where the installed OpenCV encodes it, else an animated GIF);
* ``replay.html`` (``html=True``): a standalone meshcat replay of the episode (offline, no
  external URL), opening on the path seen from above and behind its start, ceilings hidden, the
  camera's animation playing, start (green) and capture (gold) marked.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from ..constants import ACTION_NAMES, VIEW_BANK_SIZE
from ..paths import BANK_CACHE

MAX_STRIP = 32  # frames in the filmstrip of a long episode


def draw_pictures(stage: Path, ep, html: bool = True, video: bool = True) -> dict[str, str]:
    """Draw the filmstrip, the map, (``video``) the episode video and (``html``) the replay of
    ``ep`` (an :class:`~autophoto.evaluation.capture.CaptureEpisode`) into the folder ``stage``;
    returns ``{label: file name}``."""
    import matplotlib.pyplot as plt

    from .figures import filmstrip, save_figure, topdown_map

    stage = Path(stage)
    steps, views, info, tau, poses = ep.steps, list(ep.views), ep.info, ep.tau, ep.poses
    caps = [f"start  {steps[0]['score']:.2f}"]
    for k, s in enumerate(steps[1:len(views)], 1):
        caps.append(f"{k}: {ACTION_NAMES[s['action']]}{' (blocked)' if s['collided'] else ''}  {s['score']:.2f}")
    strip_views = views + [views[-1]]
    caps.append(f"CAPTURE  {info['final_score']:.2f} {'>' if info['success'] else '<='} tau {tau:.2f}")
    idx = list(range(len(strip_views)))
    if len(idx) > MAX_STRIP:  # a long episode: evenly spaced steps, always the start and the capture
        idx = sorted(set(np.linspace(0, len(idx) - 1, MAX_STRIP).round().astype(int).tolist()))
    shown = "every step" if len(idx) == len(strip_views) else f"{len(idx)} of {len(strip_views)} frames"
    title = (f"{ep.agent} in {ep.scene.name}: {len(steps) - 1} actions, "
             f"{'success' if info['success'] else 'no success'} ({shown})")
    save_figure(filmstrip([strip_views[i] for i in idx], [caps[i] for i in idx], ncols=min(8, len(idx)),
                          title=title), stage / "filmstrip.png")
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    topdown_map(ep.scene, ep.nav, path=poses, ax=ax, legend=True,
                title=f"{ep.scene.name}: start {steps[0]['score']:.2f} -> captured {info['final_score']:.2f} "
                      f"(tau {tau:.2f})")
    save_figure(fig, stage / "topdown.png")
    files = {"filmstrip": "filmstrip.png", "topdown": "topdown.png"}
    if video:
        from .video import caption_frames, write_video

        files["video"] = write_video(caption_frames(strip_views, caps), stage / "episode").name
    if html:
        from . import meshcat_viz as mv
        from .scene3d import show_episode

        with mv.open_visualizer() as session:
            show_episode(session.vis, ep.scene, poses, views, fps=2, strip_views=strip_views)
            mv.save_html(session.vis, stage / "replay.html")
        files["replay"] = "replay.html"
    return files


def capture(family: str = "lofts", seed: int = 2003, out="out/capture", agent=None, start: int = 0,
            start_seed: int = 0, pose=None, scorer=None, bank_cache=BANK_CACHE, photo_size: int = 512,
            size: int = 128, html: bool = True, bank_size: int = VIEW_BANK_SIZE, env_kwargs=None,
            video: bool = True) -> dict:
    """The main job with every picture (what ``autophoto capture`` runs):
    :func:`autophoto.evaluation.capture.capture` with :func:`draw_pictures` (``html``: the
    meshcat replay too; ``video``: the episode video). Returns the result dict (also
    ``out/result.json``)."""
    from ..evaluation.capture import capture as run_capture

    return run_capture(family, seed, out, agent=agent, start=start, start_seed=start_seed, pose=pose, scorer=scorer,
                       bank_cache=bank_cache, photo_size=photo_size, size=size, bank_size=bank_size,
                       pictures=functools.partial(draw_pictures, html=html, video=video), env_kwargs=env_kwargs)


__all__ = ["capture", "draw_pictures", "MAX_STRIP"]
