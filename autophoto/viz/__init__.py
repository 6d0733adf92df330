"""Pictures: matplotlib figures (filmstrips, top-down maps, learning curves, Table II bars)
and meshcat scenes and trajectories (a server on 127.0.0.1 that dies with its parent, and
standalone HTML replays).

The public names load on first use: ``from autophoto.viz import filmstrip, open_visualizer``.
"""

from .._lazy import exports

__getattr__, __dir__, __all__ = exports(__name__, globals(), {
    "filmstrip": ".figures", "topdown_map": ".figures", "scene_gallery": ".figures", "save_figure": ".figures",
    "learning_curves": ".figures", "bank_map": ".figures",
    "agent_learning_curves": ".evaluation", "episode_length_hist": ".evaluation",
    "open_visualizer": ".meshcat_viz", "show_trajectory": ".meshcat_viz", "animate_trajectory": ".meshcat_viz",
    "save_html": ".meshcat_viz",
    "show_scene": ".scene3d", "scene_html": ".scene3d",
    "draw_pictures": ".capture",
})
