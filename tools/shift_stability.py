"""Score stability under small shifts, with and without blur pooling (README "Blur pooling,
measured"; notebook 01 section 7): for the shipped aesthetic models, the mean |score change| when
the frame slides sideways by 1..8 px, as trained and with the same weights subsampling without the
blur (autophoto.aesthetics.model.without_blur), on views of validation homes.

    python tools/shift_stability.py [--scenes 4] [--views 8] [--out docs/shift_stability]

writes OUT.json (the curves, the command, the scenes) and OUT.png.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=4, help="first N scenes of apartments/val")
    ap.add_argument("--views", type=int, default=8, help="random navigable views per scene")
    ap.add_argument("--max-shift", type=int, default=8)
    ap.add_argument("--out", default="docs/shift_stability")
    args = ap.parse_args(argv)

    from autophoto.aesthetics.evaluate import shift_sensitivity
    from autophoto.paths import SHIPPED_AESTHETIC
    from autophoto.runs import write_json
    from autophoto.viz.aesthetics import shift_stability
    from autophoto.viz.figures import save_figure
    from autophoto.world import make_scene, split_seeds
    from autophoto.world.navigation import Navigator
    from autophoto.world.render import Renderer

    seeds = list(split_seeds("apartments/val")[1])[: args.scenes]
    views = []
    for s in seeds:
        scene = make_scene("apartments", s)
        nav, rng = Navigator(scene), np.random.default_rng(s)
        with Renderer(scene, 128 + args.max_shift, 128) as r:
            views += [r.render_rgb(nav.sample_pose(rng)) for _ in range(args.views)]
    curves = {}
    for name, w in (("aesthetic-cpu", SHIPPED_AESTHETIC),):
        curves[f"{name}, blur pooling (as trained)"] = shift_sensitivity(w, views, args.max_shift).tolist()
        curves[f"{name}, same weights, no blur"] = shift_sensitivity(w, views, args.max_shift, blur=False).tolist()
    fig = shift_stability(curves, title=f"score change under small shifts ({len(views)} views, apartments/val)")
    save_figure(fig, args.out + ".png")
    write_json(args.out + ".json", {"command": "python " + " ".join(["tools/shift_stability.py", *sys.argv[1:]]),
                                    "scenes": [["apartments", s] for s in seeds], "views_per_scene": args.views,
                                    "curves": curves})
    for k, v in curves.items():
        print(f"{k:45s} 1 px: {v[1]:.3f}   4 px: {v[4]:.3f}   8 px: {v[-1]:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
