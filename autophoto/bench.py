"""Benchmarks (``autophoto bench ...``): speeds as ratios against a baseline run in the same process."""

from __future__ import annotations

import time

import numpy as np


def _time_per_call(fn, items, warmup: int = 5, min_time: float = 1.0):
    for it in items[:warmup]:
        fn(it)
    n, t0 = 0, time.perf_counter()
    while True:
        for it in items:
            fn(it)
            n += 1
        if time.perf_counter() - t0 >= min_time:
            break
    return (time.perf_counter() - t0) / n


def bench_render(family: str = "apartments", seed: int = 1, sizes=(128, 224), n_poses: int = 100,
                 min_time: float = 1.0, baseline: bool = True) -> list[dict]:
    """Frames/s of our renderer (RGB only, and RGB + depth + segmentation) and of MuJoCo's
    stock ``mujoco.Renderer`` at default quality (4096 shadow map, 4x multisampling,
    shadows on) on the same scene and poses, in this process."""
    import mujoco

    from .world.navigation import Navigator
    from .world.render import Renderer, fovy_for
    from .world.scenes import make_scene

    scene = make_scene(family, seed)
    nav = Navigator(scene)
    rng = np.random.default_rng(0)
    poses = [nav.sample_pose(rng) for _ in range(n_poses)]
    rows = []
    for size in sizes:
        with Renderer(scene, size, size) as r:
            t_rgb = _time_per_call(r.render_rgb, poses, min_time=min_time)
            t_full = _time_per_call(r.render, poses, min_time=min_time)
        row = {"scene": scene.name, "geoms": len(scene.desc.geoms), "size": size, "rgb_fps": 1 / t_rgb,
               "full_fps": 1 / t_full}
        if baseline:
            m = scene.compile()
            m.vis.quality.shadowsize = 4096
            m.vis.quality.offsamples = 4
            m.light_castshadow[:] = 1
            m.vis.global_.fovy = fovy_for(size, size)
            d = mujoco.MjData(m)
            mujoco.mj_forward(m, d)
            stock = mujoco.Renderer(m, size, size)
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.distance, cam.elevation = 1e-4, 0.0

            def stock_render(p, cam=cam, stock=stock, d=d):
                cam.lookat[:] = (p.x, p.y, 1.5)
                cam.azimuth = p.yaw_deg
                stock.update_scene(d, cam)
                return stock.render()

            t_stock = _time_per_call(stock_render, poses, min_time=min_time)
            stock.close()
            row["stock_fps"] = 1 / t_stock
            row["speedup"] = t_stock / t_rgb
        rows.append(row)
    return rows


def format_render_table(rows) -> str:
    out = ["| scene | geoms | size | ours RGB (fps) | ours RGB+depth+seg (fps) | stock mujoco.Renderer (fps) | ratio |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(
            f"| {r['scene']} | {r['geoms']} | {r['size']}x{r['size']} | {r['rgb_fps']:.0f} | {r['full_fps']:.0f} | "
            f"{r.get('stock_fps', float('nan')):.0f} | {r.get('speedup', float('nan')):.1f}x |"
        )
    return "\n".join(out)
