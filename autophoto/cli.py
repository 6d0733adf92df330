"""The ``autophoto`` command.

    autophoto scenes gallery --family apartments --seeds 0-7 --out gallery.png
    autophoto scenes show --family lofts --seed 2003 --html out.html
    autophoto scenes info --family apartments --seed 3
    autophoto bench render
    autophoto demo --out out/demo
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _family(value: str) -> str:
    from .world.scenes import FAMILIES

    if value not in FAMILIES:
        raise argparse.ArgumentTypeError(f"unknown scene family {value!r}; choose from {', '.join(FAMILIES)}")
    return value


def _seeds(value: str) -> list[int]:
    from .world.scenes import parse_seeds

    try:
        return parse_seeds(value)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def cmd_gallery(args) -> int:
    from .viz.figures import save_figure, scene_gallery
    from .world.scenes import make_scene

    scenes = [make_scene(args.family, s) for s in args.seeds]
    fig = scene_gallery(scenes, n_views=args.views, size=args.size, seed=args.view_seed, pick=args.pick)
    out = save_figure(fig, args.out)
    print(f"gallery: {out.resolve()}")
    return 0


def cmd_show(args) -> int:
    from .viz.scene3d import scene_html
    from .world.scenes import make_scene

    scene = make_scene(args.family, args.seed)
    out, poses, _ = scene_html(scene, args.html, walk_steps=args.steps, seed=args.walk_seed, textures=args.textures)
    print(f"{scene}\nmeshcat HTML ({len(poses) - 1}-step random walk): {Path(out).resolve()}")
    return 0


def cmd_info(args) -> int:
    from .world.navigation import Navigator
    from .world.scenes import make_scene

    scene = make_scene(args.family, args.seed)
    nav = Navigator(scene)
    meta = scene.metadata()
    if args.json:
        print(json.dumps(meta, indent=1))
        return 0
    print(scene)
    print(f"bounds {scene.bounds} m, wall height {scene.height} m, navigable {nav.navigable_area:.1f} m2")
    for r in scene.rooms:
        objs = [o.category for o in scene.objects if o.room == r.name and o.category not in
                ("wall", "floor", "ceiling", "window")]
        print(f"  {r.name:16s} {r.size[0]:.2f} x {r.size[1]:.2f} m  navigable {nav.room_navigable_area(r.name):5.1f} m2"
              f"  {', '.join(sorted(set(objs)))}")
    return 0


def cmd_bench_render(args) -> int:
    from .bench import bench_render, format_render_table

    rows = bench_render(args.family, args.seed, sizes=tuple(args.sizes), min_time=args.min_time,
                        baseline=not args.no_baseline)
    print(format_render_table(rows))
    return 0


def cmd_demo(args) -> int:
    import numpy as np

    from .constants import ACTION_NAMES
    from .viz import meshcat_viz as mv
    from .viz.figures import filmstrip, save_figure, topdown_map
    from .viz.scene3d import random_walk, show_scene
    from .world.navigation import Navigator
    from .world.render import Renderer
    from .world.scenes import make_scene

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scene = make_scene(args.family, args.seed)
    nav = Navigator(scene)
    rng = np.random.default_rng(args.seed)
    poses, actions, hits = random_walk(nav, nav.sample_pose(rng), args.steps, rng)
    with Renderer(scene, 192, 192) as r:
        views = [r.render_rgb(p) for p in poses]
    caps = ["start"] + [f"{k + 1}: {ACTION_NAMES[a]}{' (blocked)' if h else ''}"
                        for k, (a, h) in enumerate(zip(actions, hits))]
    strip = save_figure(filmstrip(views, caps, ncols=8, title=f"A random tour of {scene.name}"),
                        out / "tour_filmstrip.png")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 6))
    topdown_map(scene, nav, path=poses, ax=ax, legend=True)
    topmap = save_figure(fig, out / "tour_map.png")
    from .viz.figures import scene_gallery

    gallery = save_figure(scene_gallery([make_scene(args.family, s) for s in range(args.seed, args.seed + 3)],
                                        n_views=4, size=160), out / "gallery.png")
    with mv.open_visualizer() as session:
        show_scene(session.vis, scene)
        mv.show_trajectory(session.vis, poses, views=[views[-1]])
        mv.animate_trajectory(session.vis, poses, views=views, fps=3)
        html = mv.save_html(session.vis, out / "tour.html")
    print(scene)
    for label, p in (("gallery", gallery), ("tour filmstrip", strip), ("tour map", topmap), ("meshcat HTML", html)):
        print(f"{label:15s} {Path(p).resolve()}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="autophoto", description="AutoPhoto: aesthetic photo capture in MuJoCo homes")
    sub = ap.add_subparsers(dest="command", required=True)

    sc = sub.add_parser("scenes", help="generate, inspect and show scenes").add_subparsers(dest="sub", required=True)
    g = sc.add_parser("gallery", help="a grid of random views per scene plus its top-down map (PNG)")
    g.add_argument("--family", type=_family, default="apartments")
    g.add_argument("--seeds", type=_seeds, default=_seeds("0-7"))
    g.add_argument("--out", default="gallery.png")
    g.add_argument("--views", type=int, default=4)
    g.add_argument("--size", type=int, default=160)
    g.add_argument("--view-seed", type=int, default=0)
    g.add_argument("--pick", choices=["furnished", "random"], default="furnished",
                   help="furnished: the most furnished non-close-up views of 3x as many random poses; random: the first draws")
    g.set_defaults(fn=cmd_gallery)
    s = sc.add_parser("show", help="a standalone meshcat HTML of a scene with a random walk")
    s.add_argument("--family", type=_family, default="lofts")
    s.add_argument("--seed", type=int, default=2003)
    s.add_argument("--html", default="scene.html")
    s.add_argument("--steps", type=int, default=40)
    s.add_argument("--walk-seed", type=int, default=0)
    s.add_argument("--textures", action="store_true", help="upload textures (much larger HTML)")
    s.set_defaults(fn=cmd_show)
    i = sc.add_parser("info", help="rooms, furniture and navigable area of a scene")
    i.add_argument("--family", type=_family, default="apartments")
    i.add_argument("--seed", type=int, default=0)
    i.add_argument("--json", action="store_true", help="print the full metadata as JSON")
    i.set_defaults(fn=cmd_info)

    b = sub.add_parser("bench", help="benchmarks").add_subparsers(dest="sub", required=True)
    br = b.add_parser("render", help="frames/s of the renderer vs stock mujoco.Renderer quality")
    br.add_argument("--family", type=_family, default="apartments")
    br.add_argument("--seed", type=int, default=1)
    br.add_argument("--sizes", type=int, nargs="+", default=[128, 224])
    br.add_argument("--min-time", type=float, default=2.0, help="seconds per measurement")
    br.add_argument("--no-baseline", action="store_true")
    br.set_defaults(fn=cmd_bench_render)

    d = sub.add_parser("demo", help="the main job: build a scene, render a tour, write a gallery and an HTML")
    d.add_argument("--out", default="out/demo")
    d.add_argument("--family", type=_family, default="apartments")
    d.add_argument("--seed", type=int, default=3)
    d.add_argument("--steps", type=int, default=23)
    d.set_defaults(fn=cmd_demo)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.fn(args) or 0)
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        print(f"autophoto: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
