"""Benchmarks (``autophoto bench ...``): speeds as ratios against a baseline run in the same process
(``bench train``: in the same invocation, its workers being processes of their own)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .errors import InputError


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


def _interleaved(fns: dict, items, min_time: float, warmup: int = 3) -> dict:
    """ms per call of each of ``fns`` over ``items``, measured in interleaved rounds (each round
    calls every fn on every item) so that a load that comes and goes hits them alike:
    ``{name: (median over calls, fastest call)}``."""
    for fn in fns.values():
        for it in items[:warmup]:
            fn(it)
    times = {k: [] for k in fns}
    t0 = time.perf_counter()
    while True:
        for k, fn in fns.items():
            for it in items:
                t1 = time.perf_counter()
                fn(it)
                times[k].append(time.perf_counter() - t1)
        if time.perf_counter() - t0 >= min_time * len(fns):
            break
    return {k: (1000 * float(np.median(v)), 1000 * float(np.min(v))) for k, v in times.items()}


def bench_decide(family: str = "apartments", seed: int = 1, n_frames: int = 16, min_time: float = 1.0,
                 threads: int = 1, agent=None, scorer=None, onnx: bool = True) -> dict:
    """One decision at batch 1 on ``threads`` torch threads (frame -> action: preprocess, CNN,
    LSTM): today's step path (the env's single-view observe, ``Scorer.score_and_features``, then
    ``PPOAgent.act``) vs the runtime's :class:`~autophoto.runtime.PolicyPhotographer`
    (reference, ``fast`` with the frozen TorchScript CNN and, when ``onnx`` and onnxruntime is
    installed, ``fast`` with the ONNX Runtime CNN on ``threads`` intra-op threads), and the
    render of the view for context, in this process, interleaved, on ``n_frames`` frames of
    random poses of scene ``family/seed`` at the scorer's input size. Also checks that each fast
    path's actions are the reference's on those frames (same seeds). ``onnx_missing``: why the
    onnx backend was not measured (None when it was, or when ``onnx`` is False)."""
    import torch

    from .agents.ppo import load_agent
    from .env.photo_env import default_scorer
    from .runtime import PolicyPhotographer
    from .runtime.fast import onnx_missing
    from .world.navigation import Navigator
    from .world.render import Renderer
    from .world.scenes import make_scene

    old = torch.get_num_threads()
    torch.set_num_threads(int(threads))
    try:
        agent = agent if agent is not None else load_agent()
        scorer = scorer if scorer is not None else default_scorer()
        size = scorer.preset.input_size
        scene = make_scene(family, seed)
        nav = Navigator(scene)
        rng = np.random.default_rng(0)
        poses = [nav.sample_pose(rng) for _ in range(n_frames)]
        with Renderer(scene, size, size) as r:
            frames = [r.render_rgb(p) for p in poses]
            t_render = _interleaved({"render": r.render_rgb}, poses, min_time)["render"]
        ref = PolicyPhotographer(agent, scorer)
        fast = {"runtime_fast": PolicyPhotographer(agent, scorer, fast=True)}
        missing = onnx_missing() if onnx else None
        if onnx and missing is None:
            fast["runtime_onnx"] = PolicyPhotographer(agent, scorer, fast=True, backend="onnx")
        same = {k: _same_actions(ref, ph, frames) for k, ph in fast.items()}
        held = {"state": None, "start": np.ones(1, dtype=bool)}

        def step_path(rgb):  # what AutoPhotoEnv.step + PPOAgent.act do per decision, minus the render
            _, f = scorer.score_and_features([rgb], layers="multi")
            _, held["state"] = agent.act(f, held["state"], held["start"])
            held["start"] = np.zeros(1, dtype=bool)

        fns = {"step_path": step_path, "runtime": ref.act, **{k: ph.act for k, ph in fast.items()}}
        t = _interleaved(fns, frames, min_time)
        res = {"scene": scene.name, "size": size, "threads": torch.get_num_threads(), "frames": len(frames),
               "render_ms": t_render, **{f"{k}_ms": v for k, v in t.items()},
               "speedup": t["step_path"][0] / t["runtime_fast"][0], "identical_actions": same["runtime_fast"],
               "onnx_missing": missing}
        if "runtime_onnx" in t:
            res["speedup_onnx"] = t["step_path"][0] / t["runtime_onnx"][0]
            res["identical_actions_onnx"] = same["runtime_onnx"]
        return res
    finally:
        torch.set_num_threads(old)


def _same_actions(ref, fast, frames, seeds=(0, 1, 2)) -> bool:
    """The two photographers choose the same actions on ``frames`` (one episode per seed)."""
    for s in seeds:
        ref.reset(seed=s)
        a = [ref.act(f) for f in frames]
        fast.reset(seed=s)
        if a != [fast.act(f) for f in frames]:
            return False
    return True


def format_decide(res: dict) -> str:
    def row(name, key):
        med, low = res[key]
        return f"| {name} | {med:.2f} | {low:.2f} | {res['step_path_ms'][0] / med:.2f}x |"

    onnx = "runtime_onnx_ms" in res
    lines = [f"one decision at batch 1, {res['threads']} torch thread(s), {res['frames']} frames of {res['scene']} "
             f"at {res['size']} px", "", "| path | ms (median) | ms (fastest) | ratio vs today's step path |",
             "|---|---|---|---|", row("today's step path (env observe + PPOAgent.act)", "step_path_ms"),
             row("runtime, reference (Scorer + PPOAgent.act)", "runtime_ms"),
             row("runtime, fast (folded + frozen TorchScript CNN, lean LSTM step)", "runtime_fast_ms")]
    if onnx:
        lines.append(row("runtime, fast, onnx (folded CNN in ONNX Runtime, lean LSTM step)", "runtime_onnx_ms"))
    lines += [f"| render of the {res['size']} px view (context) | {res['render_ms'][0]:.2f} | "
              f"{res['render_ms'][1]:.2f} | |", ""]
    if res.get("onnx_missing"):
        lines.append(f"onnx backend not measured: {res['onnx_missing']} (pip install 'autophoto[onnx]')")
    same = res["identical_actions"] and res.get("identical_actions_onnx", True)
    ms = f"{res['runtime_fast_ms'][0]:.2f} ms (torchscript)"
    ratio = f"{res['speedup']:.2f}x"
    if onnx:
        ms += f", {res['runtime_onnx_ms'][0]:.2f} ms (onnx)"
        ratio += f", {res['speedup_onnx']:.2f}x"
    lines.append(f"decide: {ms} vs today's {res['step_path_ms'][0]:.2f} ms: {ratio}; "
                 f"identical actions on these frames: {'yes' if same else 'NO'}")
    if not same:
        lines.append("identical actions: torchscript " + ("yes" if res["identical_actions"] else "NO")
                     + (", onnx " + ("yes" if res["identical_actions_onnx"] else "NO") if onnx else ""))
    return "\n".join(lines)


# ------------------------------------------------------------------------------ training throughput
def _train_worker(out: str, steps: int, seed: int, threads: int, n_scenes: int, bank_cache: str, bank_size: int,
                  weights: str | None, overrides: dict, worker_threads: int | None = None) -> None:
    """One training process of :func:`bench_train`: the cpu recipe (its envs, rollout, network)
    on the first ``n_scenes`` training apartments for ``steps`` steps, with ``threads`` threads
    for torch and for llvmpipe (set before either starts); its env workers, if any, with
    ``worker_threads`` each."""
    from ._proc import limit_threads

    limit_threads(threads)
    from .agents import ppo

    cfg = ppo.preset("cpu", total_steps=int(steps), seed=int(seed), milestones=(), checkpoint_minutes=10_000.0,
                     **overrides).with_env({"scenes": _bench_scenes(n_scenes), "bank_size": int(bank_size)})
    placement = None
    if worker_threads is not None and cfg.env_workers > 1:
        from .env.workers import Placement

        placement = Placement(cpus=int(worker_threads))
    ppo.train(cfg, out, scorer=_bench_scorer(weights), bank_cache=bank_cache, device="cpu", progress=False,
              placement=placement)


def _bench_scenes(n_scenes: int) -> tuple:
    from .world.scenes import split_seeds

    family, seeds = split_seeds("apartments/train")
    return tuple((family, int(s)) for s in seeds[:n_scenes])


def _bench_scorer(weights: str | None):
    from .aesthetics.model import Scorer, load_weights
    from .env.photo_env import default_scorer

    return default_scorer() if weights is None else Scorer(load_weights(weights))


def _steps_per_s(run: Path) -> tuple[float, int]:
    """Env steps/s of a finished worker's run between its first and last logged rollouts (setup,
    bank loading and the first rollout left out), and the number of rollouts that spans."""
    import csv

    rows = [r for r in csv.DictReader((run / "progress.csv").open())
            if r.get("time/wall_minutes") and r.get("time/total_timesteps")]
    if len(rows) < 2:
        raise InputError(f"{run}: fewer than two logged rollouts; give more --steps")
    (s0, t0), (s1, t1) = [(float(r["time/total_timesteps"]), float(r["time/wall_minutes"])) for r in (rows[0], rows[-1])]
    return (s1 - s0) / (60 * (t1 - t0)), len(rows) - 1


def bench_train(layouts=(1, 2), steps: int = 6144, threads: int | None = None, n_scenes: int = 4,
                bank_cache=None, bank_size: int = 2000, weights: str | None = None,
                progress: bool = True, overrides: dict | None = None, env_workers=None) -> list[dict]:
    """Aggregate training throughput (env steps/s) of the cpu recipe when the machine's
    ``threads`` (default: its cores) are given to W concurrent training processes, each with
    ``threads // W`` threads, for each W in ``layouts``: how an ablation grid's points are best
    run on one machine. The first layout is the baseline of the ratios. Banks come from
    ``bank_cache`` (built there first when missing, before any timing). ``overrides``: AgentConfig
    fields for every worker (small configurations in the tests).

    ``env_workers`` (a tuple of counts; replaces ``layouts``): ONE training run per count E, with
    every thread, its environments split over E env workers (:mod:`autophoto.env.workers`, E
    processes of ``threads // E`` threads beside the learner): how much one run gains from them.
    The first count is the baseline."""
    import multiprocessing as mp
    import os
    import tempfile

    from .paths import BANK_CACHE

    threads = int(threads or os.cpu_count() or 1)
    bank_cache = str(bank_cache or BANK_CACHE)
    if env_workers is not None:
        from .env.workers import check_workers

        n_envs = ppo_n_envs(overrides)
        for e in env_workers:
            check_workers(n_envs, e)
        if not env_workers:
            raise InputError("env_workers must name at least one count of env workers")
        layouts = tuple(env_workers)
    bad = [w for w in layouts if not isinstance(w, int) or w < 1 or w > threads]
    if env_workers is None and (not layouts or bad):
        raise InputError(f"layouts must be worker counts between 1 and {threads} (the threads), got {list(layouts)}")
    # the banks first, so that no timed worker builds one
    from .env.threshold import build_bank
    from .world.scenes import make_scene

    scorer = _bench_scorer(weights)
    for family, seed in _bench_scenes(n_scenes):
        build_bank(make_scene(family, seed), scorer.score, scorer.hash, n=bank_size, cache_dir=bank_cache,
                   progress=progress)
    del scorer
    ctx = mp.get_context("spawn")
    rows = []
    with tempfile.TemporaryDirectory(prefix="autophoto-bench-train-") as tmp:
        for w in layouts:
            each = max(1, threads // w)
            if env_workers is not None:  # one run with every thread, its envs over w env workers
                procs = [ctx.Process(target=_train_worker, args=(f"{tmp}/w{w}-0", steps, 0, threads, n_scenes,
                                                                 bank_cache, bank_size, weights,
                                                                 {**dict(overrides or {}), "env_workers": w}, each))]
            else:
                procs = [ctx.Process(target=_train_worker, args=(f"{tmp}/w{w}-{k}", steps, k, each, n_scenes,
                                                                 bank_cache, bank_size, weights,
                                                                 dict(overrides or {})))
                         for k in range(w)]
            t0 = time.perf_counter()
            for pr in procs:
                pr.start()
            for pr in procs:
                pr.join()
            failed = [k for k, pr in enumerate(procs) if pr.exitcode != 0]
            if failed:
                raise RuntimeError(f"bench train: worker(s) {failed} of the {w}-worker layout failed (exit codes "
                                   f"{[procs[k].exitcode for k in failed]})")
            rates = [_steps_per_s(Path(f"{tmp}/w{w}-{k}")) for k in range(len(procs))]
            if env_workers is not None:
                rows.append({"env_workers": w, "workers": 1, "threads_each": threads, "worker_threads": each,
                             "steps_each": int(steps), "steps_per_s_each": [round(rates[0][0], 2)],
                             "steps_per_s": rates[0][0], "rollouts_timed": [rates[0][1]],
                             "wall_s": time.perf_counter() - t0})
                if progress:
                    print(f"1 run, {w} env worker(s): {rows[-1]['steps_per_s']:.1f} steps/s", flush=True)
                continue
            rows.append({"workers": w, "threads_each": each, "steps_each": int(steps),
                         "steps_per_s_each": [round(r, 2) for r, _ in rates], "steps_per_s": sum(r for r, _ in rates),
                         "rollouts_timed": [n for _, n in rates], "wall_s": time.perf_counter() - t0})
            if progress:
                print(f"{w} worker(s) x {each} thread(s): {rows[-1]['steps_per_s']:.1f} steps/s", flush=True)
    base = rows[0]["steps_per_s"]
    for r in rows:
        r["ratio"] = r["steps_per_s"] / base
    return rows


def bench_learner(steps: int = 2048, threads: int | None = None, overrides: dict | None = None) -> dict:
    """Steps/s of the cpu recipe's learner alone: its network and PPO (rollouts of the policy's
    forward passes, then the update) on environments that cost nothing (random observations of
    the cpu model's feature size), in this process on ``threads`` torch threads (default: as
    set). What a run's steps/s tends to as env workers take the environments' cost off it: the
    learner's bottleneck. One iteration is run first, untimed."""
    import gymnasium as gym
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    from .aesthetics.model import make_model
    from .agents import ppo

    cfg = ppo.preset("cpu", **dict(overrides or {}))
    dim = int(make_model("cpu").feature_dim(cfg.env.features))  # the features of the cpu aesthetic model

    class NullEnv(gym.Env):
        def __init__(self, seed: int):
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
            self.action_space = gym.spaces.Discrete(cfg.env.n_actions)
            self.rng, self.t = np.random.default_rng(seed), 0

        def reset(self, *, seed=None, options=None):
            self.t = 0
            return self.rng.standard_normal(dim).astype(np.float32), {}

        def step(self, action):
            self.t += 1
            return (self.rng.standard_normal(dim).astype(np.float32), float(self.rng.standard_normal()), False,
                    self.t >= cfg.env.max_actions, {})

    old = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(int(threads))
    try:
        env = VecMonitor(DummyVecEnv([lambda k=k: NullEnv(k) for k in range(cfg.n_envs)]))
        model = ppo.make_model(cfg, env, device="cpu")
        per_iter = cfg.n_envs * cfg.n_steps
        model.learn(per_iter)
        n = max(1, int(steps) // per_iter) * per_iter
        t0 = time.perf_counter()
        model.learn(n, reset_num_timesteps=False)
        dt = time.perf_counter() - t0
        env.close()
        return {"steps_per_s": n / dt, "iteration_s": dt * per_iter / n, "iteration_steps": per_iter, "steps": n,
                "threads": torch.get_num_threads()}
    finally:
        torch.set_num_threads(old)


def ppo_n_envs(overrides: dict | None) -> int:
    """The number of environments of :func:`bench_train`'s runs (the cpu recipe's, or the override)."""
    from .agents import ppo

    return int((overrides or {}).get("n_envs", ppo.PRESETS["cpu"].n_envs))


def format_train(rows: list[dict]) -> str:
    """The table :func:`bench_train` prints."""
    if rows and "env_workers" in rows[0]:
        lines = ["| env workers (one run) | threads each | steps/s | ratio |", "|---|---|---|---|"]
        for r in rows:
            each = "all in the learner" if r["env_workers"] == 1 else f"{r['worker_threads']} per worker"
            lines.append(f"| {r['env_workers']} | {each} | {r['steps_per_s']:.1f} | {r['ratio']:.2f}x |")
        return "\n".join(lines)
    lines = ["| workers x threads | steps/s (all workers) | per worker | ratio |", "|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['workers']} x {r['threads_each']} | {r['steps_per_s']:.1f} | "
                     f"{', '.join(f'{x:.1f}' for x in r['steps_per_s_each'])} | {r['ratio']:.2f}x |")
    return "\n".join(lines)
