"""Scene-level meshcat helpers built on :mod:`autophoto.viz.meshcat_viz`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from . import meshcat_viz as mv

HIDDEN_BY_DEFAULT = ("ceiling", "ceiling_light", "beam")


def show_scene(vis, scene, textures: bool = False, hide_categories: Sequence[str] = HIDDEN_BY_DEFAULT,
               model=None, prefix: str = "scene") -> int:
    """Draw every geom of ``scene`` (ceilings hidden so the home is seen from above).

    Returns the number of geoms drawn. Also hides meshcat's ground grid, which would
    flicker against the floors.
    """
    model = model if model is not None else scene.compile()
    cats = np.array([scene.objects[o].category for o in scene.geom_object_id])
    hidden = set(np.nonzero(np.isin(cats, list(hide_categories)))[0].tolist())
    n = mv.show_model(vis, model, prefix=prefix, textures=textures, hide=lambda g: g in hidden)
    v = vis.vis if hasattr(vis, "vis") else vis
    v["/Grid"].set_property("visible", False)
    return n


def show_episode(vis, scene, poses, views, fps: float = 2.0, strip_views=None) -> None:
    """An episode as a meshcat replay: the home (ceilings hidden), the path with the last view at
    its end, the camera's walk along it as an animation (``strip_views``: the frames it shows,
    default ``views``), and the viewer opening above and behind the path, not inside a wall."""
    show_scene(vis, scene)
    mv.show_trajectory(vis, poses, views=[views[-1]])
    mv.animate_trajectory(vis, poses, views=list(strip_views if strip_views is not None else views)[: len(poses)],
                          fps=fps)
    mv.overview_camera(vis, poses)


def show_trajectory(vis, poses, views=None, **kw) -> None:
    mv.show_trajectory(vis, poses, views=views, **kw)


def random_walk(navigator, start, n_steps: int, rng: np.random.Generator, capture: bool = False):
    """A random walk over the nine actions (CAPTURE excluded unless ``capture``).

    Returns (poses, actions, collisions) with ``len(poses) == n_steps + 1``.
    """
    from ..constants import CAPTURE_ACTION, N_ACTIONS

    acts = [a for a in range(N_ACTIONS) if capture or a != CAPTURE_ACTION]
    poses, actions, collisions = [start], [], []
    for _ in range(n_steps):
        a = int(acts[int(rng.integers(0, len(acts)))])
        p, hit = navigator.move(poses[-1], a)
        poses.append(p)
        actions.append(a)
        collisions.append(hit)
    return poses, actions, collisions


def scene_html(scene, path, walk_steps: int = 40, seed: int = 0, view_size: int = 160, textures: bool = False,
               fps: float = 4.0):
    """A standalone meshcat HTML of ``scene`` with an animated random walk.

    The server is started and stopped here; nothing is left running.
    """
    from ..world.navigation import Navigator
    from ..world.render import Renderer

    nav = Navigator(scene)
    rng = np.random.default_rng([seed, scene.seed])
    poses, actions, _ = random_walk(nav, nav.sample_pose(rng), walk_steps, rng)
    with Renderer(scene, view_size, view_size) as r:
        views = [r.render_rgb(p) for p in poses]
    with mv.open_visualizer() as session:
        show_scene(session.vis, scene, textures=textures)
        mv.show_trajectory(session.vis, poses, views=[views[-1]])
        mv.animate_trajectory(session.vis, poses, fps=fps, views=views)
        out = mv.save_html(session.vis, path)
    return out, poses, views


def tour(family: str, seed: int, out, steps: int = 23) -> dict:
    """A scene's random tour into the folder ``out``: a filmstrip of the walk's views, the walk on
    the top-down map, a gallery of this scene and the next two, and a meshcat HTML replay.
    Returns ``{"scene": scene, "files": {label: path}}``."""
    from pathlib import Path

    import matplotlib.pyplot as plt

    from ..constants import ACTION_NAMES
    from ..world.navigation import Navigator
    from ..world.render import Renderer
    from ..world.scenes import make_scene
    from .figures import filmstrip, save_figure, scene_gallery, topdown_map

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scene = make_scene(family, seed)
    nav = Navigator(scene)
    rng = np.random.default_rng(seed)
    poses, actions, hits = random_walk(nav, nav.sample_pose(rng), steps, rng)
    with Renderer(scene, 192, 192) as r:
        views = [r.render_rgb(p) for p in poses]
    caps = ["start"] + [f"{k + 1}: {ACTION_NAMES[a]}{' (blocked)' if h else ''}"
                        for k, (a, h) in enumerate(zip(actions, hits))]
    strip = save_figure(filmstrip(views, caps, ncols=8, title=f"A random tour of {scene.name}"),
                        out / "tour_filmstrip.png")
    fig, ax = plt.subplots(figsize=(6, 6))
    topdown_map(scene, nav, path=poses, ax=ax, legend=True)
    topmap = save_figure(fig, out / "tour_map.png")
    gallery = save_figure(scene_gallery([make_scene(family, s) for s in range(seed, seed + 3)], n_views=4, size=160),
                          out / "gallery.png")
    with mv.open_visualizer() as session:
        show_scene(session.vis, scene)
        mv.show_trajectory(session.vis, poses, views=[views[-1]])
        mv.animate_trajectory(session.vis, poses, views=views, fps=3)
        html = mv.save_html(session.vis, out / "tour.html")
    return {"scene": scene, "files": {"gallery": gallery, "tour filmstrip": strip, "tour map": topmap,
                                      "meshcat HTML": html}}
