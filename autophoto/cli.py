"""The ``autophoto`` command.

    autophoto scenes gallery --family apartments --seeds 0-7 --out gallery.png
    autophoto scenes show --family lofts --seed 2003 --html out.html
    autophoto scenes info --family apartments --seed 3
    autophoto bench render
    autophoto tour --out out/tour
    autophoto train --preset cpu --out runs/agent-cpu [--resume]
    autophoto evaluate --split apartments/test --split lofts/test --json out.json
    autophoto study --split lofts/test --json study.json
    autophoto capture --family lofts --seed 2003 --out out/capture
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _default_weights() -> Path:
    return Path(__file__).resolve().parent / "weights" / "aesthetic-cpu.pt"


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


def cmd_bench_env(args) -> int:
    from .env import photo_env
    from .env.vector import bench_env, format_env_table

    res = bench_env(n_envs=args.n_envs, steps=args.steps, split=args.split, n_scenes=args.n_scenes,
                    bank_size=args.bank_size, bank_cache=args.bank_cache, size=args.size,
                    scorer=photo_env.default_scorer(), seed=args.seed, cache_size=args.cache_size)
    print(format_env_table(res))
    return 0


def cmd_tour(args) -> int:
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


def cmd_aes_train(args) -> int:
    from .aesthetics.recipe import train_recipe

    res = train_recipe(args.preset, args.out, data_root=args.data, resume=args.resume,
                       modes=("full", "ven") if args.mode == "both" else (args.mode,), iterations=args.iterations,
                       threads=args.threads)
    for mode, r in res.items():
        state = "done" if r.iterations >= (args.iterations or r.iterations) and r.weights.exists() else "interrupted"
        print(f"{mode}: {r.iterations} iterations, {r.wall_s / 60:.1f} min, {state}: {r.weights.resolve()}")
    return 0


def cmd_aes_evaluate(args) -> int:
    from .aesthetics.evaluate import format_table, write_json
    from .aesthetics.recipe import evaluate_weights

    weights = {"ours": args.weights}
    if args.ven:
        weights = {"VEN-like": args.ven, **weights}
    res = evaluate_weights(weights, args.data, preset=args.preset, pixel_baseline=not args.no_pixel_baseline)
    print(format_table(res))
    if args.json:
        print(f"json: {write_json(args.json, res).resolve()}")
    return 0


def _data_run(fn, args, **kw) -> int:
    try:
        res = fn(args.out, args.n, args.split, args.seed, max_scenes=args.max_scenes, overwrite=args.overwrite,
                 progress=not args.quiet, **kw)
    except FileExistsError as e:
        print(f"autophoto: error: {e}", file=sys.stderr)
        return 2
    if res["skipped"]:
        print(f"{Path(res['out']).resolve()}: already complete (same arguments); nothing to do")
    else:
        rate = res.get("views_per_s", res.get("images_per_s"))
        print(f"{Path(res['out']).resolve()}: {res['n']} images in {res['seconds']:.1f} s ({rate:.1f}/s)")
    return 0


def cmd_data_ava(args) -> int:
    from .aesthetics.datagen import make_ava_like

    return _data_run(make_ava_like, args, size=args.size)


def cmd_data_cpc(args) -> int:
    from .aesthetics.datagen import make_cpc_like

    return _data_run(make_cpc_like, args, size=(args.width, args.height), hfov_deg=args.hfov, n_crops=args.crops,
                     n_annotators=args.annotators)


def cmd_train(args) -> int:
    from .agents import ppo

    over = {}
    if args.steps is not None:
        over["total_steps"] = args.steps
    if args.seed is not None:
        over["seed"] = args.seed
    for k in ("features", "n_actions"):
        if getattr(args, k) is not None:
            over[k] = getattr(args, k)
    for flag, key in (("no_lstm", "lstm"), ("no_score_diff", "score_diff"), ("no_exploration", "exploration")):
        if getattr(args, flag):
            over[key] = False
    cfg = ppo.preset(args.preset, **over)
    scorer = None
    if args.weights:
        from .aesthetics.model import Scorer, load_weights

        scorer = Scorer(load_weights(args.weights))
    model, state = ppo.train(cfg, args.out, resume=args.resume, scorer=scorer, bank_cache=args.bank_cache,
                             device=args.device)
    print(f"trained {model.num_timesteps} steps in {state['wall_s'] / 60:.1f} min -> {Path(args.out) / 'final.zip'}")
    return 0


def _eval_scenes(args) -> list:
    from .evaluation.protocol import scene_keys

    if args.family is not None or args.seeds is not None:
        if args.family is None or args.seeds is None:
            raise ValueError("give --family and --seeds together (or --split)")
        return [(args.family, s) for s in args.seeds]
    return scene_keys(args.split or ["apartments/test"])


def _run_evaluation(args, names: list[str], scenes: list, figures=None) -> dict:
    from .evaluation import protocol as P
    from .evaluation.methods import PROBING, make_method

    rules = ["moves", "actions"] if args.budget == "both" else [args.budget]
    by_rule = {}
    for k, rule in enumerate(rules):
        # the rule only changes what probes cost: Random, Rule of Thirds and Key Frame never
        # probe (the same episodes under both rules) and the learned agents have no budget
        run_names = [m for m in names if k == 0 or m in PROBING]
        if not run_names:
            continue
        methods = {m: make_method(m, agent=args.agent, imitation=args.imitation, deterministic=args.deterministic)
                   for m in run_names}
        ck = None
        if args.checkpoint:
            ck = Path(f"{args.checkpoint}.{rule}.json")
        print(f"budget rule {rule!r}: {', '.join(run_names)} on {len(scenes)} scenes x {args.episodes_per_scene} "
              "episodes", flush=True)
        by_rule[rule] = P.evaluate(methods, scenes, episodes_per_scene=args.episodes_per_scene, seed=args.seed,
                                   budget_rule=rule, budget_limit=args.budget_limit, bank_cache=args.bank_cache,
                                   n_envs=args.n_envs, checkpoint=ck)
    return P.combine_budget_rules(by_rule) if len(by_rule) > 1 else next(iter(by_rule.values()))


def _invocation(args, drop=("--record-cards", "--record-card")) -> str:
    """The command line that is running, as a card records it (without the recording flags)."""
    return " ".join(["autophoto"] + [a for a in getattr(args, "argv", sys.argv[1:]) if a not in drop])


def _artifact_card(method: str, args) -> Path:
    """The JSON card beside the artifact a learned method was loaded from."""
    from .agents.ppo import SHIPPED_AGENT
    from .evaluation.methods import SHIPPED_IMITATION

    path = Path((args.agent or SHIPPED_AGENT) if method == "autophoto" else (args.imitation or SHIPPED_IMITATION))
    card = path.with_suffix(".json")
    if not card.exists():
        raise FileNotFoundError(f"{card}: no card beside {path} to record the metrics in; write one first or drop "
                                "--record-cards")
    return card


def cmd_evaluate(args) -> int:
    from .evaluation import protocol as P
    from .evaluation.methods import known_methods

    names = [m.strip() for m in args.methods.split(",") if m.strip()]
    known = known_methods()
    bad = [m for m in names if P.canonical_method(m) not in known]
    if bad:
        raise ValueError(f"unknown method(s) {', '.join(bad)}; known methods: {', '.join(known)}")
    names = [P.canonical_method(m) for m in names]
    res = _run_evaluation(args, names, _eval_scenes(args))
    if args.json:
        P.save_results(res, args.json)
    print(P.table2_markdown(res))
    if args.figures:
        from .viz.evaluation import episode_length_hist, table2_bars
        from .viz.figures import save_figure

        out = Path(args.figures)
        save_figure(table2_bars(res), out / "table2.png")
        save_figure(episode_length_hist(res), out / "episode_lengths.png")
        print(f"figures in {out.resolve()}")
    if args.json:
        print(f"results: {Path(args.json).resolve()}")
    if args.record_cards:
        from .agents.ppo import record_metrics
        from .evaluation.methods import is_learned

        for m in (m for m in names if is_learned(m)):
            card = _artifact_card(m, args)
            record_metrics(card, {"table2": P.card_table2(res, m, _invocation(args))})
            print(f"recorded {m}'s Table II in {card}")
    return 0


def cmd_study(args) -> int:
    from .evaluation import protocol as P
    from .evaluation.study import format_study, pairs_from_records, preference_study

    method = P.canonical_method(args.method)
    if args.results:
        res = P.load_results(args.results)
        if method not in res["episodes"]:
            raise ValueError(f"{args.results} holds no episodes of {method!r} (it has: {', '.join(res['episodes'])})")
    else:
        args.budget = "moves"
        res = _run_evaluation(args, [method], _eval_scenes(args))
    pairs = pairs_from_records(res["episodes"][method], n=args.photos, seed=args.seed)
    out = preference_study(pairs, n_participants=args.participants, seed=args.seed)
    out["method"], out["scenes"] = method, res["config"]["scenes"]
    print(format_study(out))
    if args.json:
        from .aesthetics.datagen import write_text_atomic

        write_text_atomic(Path(args.json), json.dumps(out, indent=1, default=str))
        print(f"results: {Path(args.json).resolve()}")
    if args.record_card:
        from .agents.ppo import record_metrics
        from .evaluation.methods import is_learned

        if not is_learned(method):
            raise ValueError(f"--record-card records into a learned method's card; {method!r} has none")
        card = _artifact_card(method, args)
        keep = ("mean", "se", "n_judgements", "n_kept", "t", "p")
        record_metrics(card, {"preference_study": {**{k: out.get(k) for k in keep}, "command": _invocation(args)}})
        print(f"recorded the study in {card}")
    return 0


def cmd_capture(args) -> int:
    from .agents.ppo import load_agent
    from .evaluation.capture import capture
    from .evaluation.methods import make_method

    pose = None
    if args.pose:
        try:
            pose = tuple(float(v) for v in args.pose.split(","))
            assert len(pose) == 3
        except (ValueError, AssertionError):
            raise ValueError(f"--pose must be x,y,yaw (metres, metres, degrees), got {args.pose!r}") from None
    if args.method == "autophoto":
        agent = load_agent(args.agent, deterministic=args.deterministic)
    else:
        agent = make_method(args.method, agent=args.agent, imitation=args.imitation, deterministic=args.deterministic)
        if not hasattr(agent, "act"):
            raise ValueError(f"capture runs a learned agent (autophoto or imitation), not {args.method!r}")
    res = capture(args.family, args.seed, args.out, agent=agent, start=args.start, start_seed=args.start_seed,
                  pose=pose, bank_cache=args.bank_cache, photo_size=args.photo_size, html=not args.no_html)
    verdict = "beats" if res["success"] else "does not beat"
    print(f"{res['scene']}: {res['agent']} took {res['steps']} actions; score {res['initial_score']:.3f} -> "
          f"{res['final_score']:.3f}, which {verdict} the local threshold tau = {res['tau']:.3f}")
    for label, p in res["files"].items():
        print(f"{label:10s} {Path(p).resolve()}")
    return 0


def cmd_imitation_train(args) -> int:
    from .agents.imitation import imitation_recipe

    over = {}
    if args.demos is not None:
        over["n_demos"] = args.demos
    if args.epochs is not None:
        over["epochs"] = args.epochs
    scorer = None
    if args.weights:
        from .aesthetics.model import Scorer, load_weights

        scorer = Scorer(load_weights(args.weights))
    cmd = f"autophoto imitation train --preset {args.preset} --out {args.out}"
    path = imitation_recipe(args.out, preset=args.preset, scorer=scorer, bank_cache=args.bank_cache, command=cmd,
                            **over)
    print(f"imitation policy: {Path(path).resolve()} (card beside it)")
    return 0


def cmd_bank_build(args) -> int:
    from .aesthetics.model import Scorer, load_weights
    from .constants import TAU_K
    from .env.threshold import beat_rate, build_bank
    from .world.scenes import make_scene, split_seeds

    family, seeds = split_seeds(args.split)
    if args.max_scenes:
        seeds = seeds[: args.max_scenes]
    scorer = Scorer(load_weights(args.weights))
    print("| scene | views | scene mean | scene std | beat tau (knn) | beat tau (radius 2 m) |\n|---|---|---|---|---|---|")
    for seed in seeds:
        bank = build_bank(make_scene(family, seed), scorer.score, scorer.hash, n=args.n, cache_dir=args.cache,
                          progress=not args.quiet)
        k = min(TAU_K, len(bank))  # a bank smaller than the paper's K uses all its samples
        print(f"| {bank.scene} | {len(bank)} | {bank.scene_mean:.3f} | {bank.scene_std:.3f} | "
              f"{100 * beat_rate(bank, k=k):.1f} % | {100 * beat_rate(bank, rule='radius', k=k):.1f} % |", flush=True)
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
    be = b.add_parser("env", help="env-steps/s: naive loop vs batched env (no cache / cache) vs bare CNN forward")
    be.add_argument("--n-envs", type=int, default=8)
    be.add_argument("--steps", type=int, default=200, help="vector steps per configuration")
    be.add_argument("--split", default="apartments/train")
    be.add_argument("--n-scenes", type=int, default=2, help="first scenes of the split to use")
    be.add_argument("--bank-size", type=int, default=200)
    be.add_argument("--bank-cache", default="runs/banks")
    be.add_argument("--size", type=int, default=128, help="rendered view size in pixels")
    be.add_argument("--cache-size", type=int, default=50_000)
    be.add_argument("--seed", type=int, default=0)
    be.set_defaults(fn=cmd_bench_env)

    ae = sub.add_parser("aesthetics", help="train and evaluate the aesthetic model").add_subparsers(
        dest="sub", required=True)
    at = ae.add_parser("train", help="generate the training sets, train ours and the VEN-like baseline")
    at.add_argument("--preset", choices=["cpu", "paper"], default="cpu")
    at.add_argument("--out", required=True)
    at.add_argument("--data", default=None, help="where the synthetic sets live (default OUT/data)")
    at.add_argument("--mode", choices=["both", "full", "ven"], default="both")
    at.add_argument("--iterations", type=int, default=None, help="override the recipe's iteration count")
    at.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    at.add_argument("--resume", action="store_true", help="continue from OUT/*/checkpoint.pt")
    at.set_defaults(fn=cmd_aes_train)
    ev = ae.add_parser("evaluate", help="Table I on held-out sets (apartments/test)")
    ev.add_argument("--weights", default=str(_default_weights()), help="our model (default: the shipped weights)")
    ev.add_argument("--ven", default=None, help="VEN-like baseline weights to compare against")
    ev.add_argument("--data", default="runs/data", help="where the held-out sets are (generated when missing)")
    ev.add_argument("--preset", choices=["cpu", "paper"], default="cpu")
    ev.add_argument("--json", default=None)
    ev.add_argument("--no-pixel-baseline", action="store_true")
    ev.set_defaults(fn=cmd_aes_evaluate)

    da = sub.add_parser("data", help="synthetic AVA-like and CPC-like sets (rated by the simulated panel)"
                        ).add_subparsers(dest="sub", required=True)
    for name, helptext in (("ava-like", "rendered views with AVA-style vote counts (AVA.txt, tags.txt, images/)"),
                           ("cpc-like", "wide views with 24 scored crops each (images/, CollectedAnnotationsRaw/)")):
        p = da.add_parser(name, help=helptext)
        p.add_argument("--out", required=True)
        p.add_argument("--n", type=int, required=True, help="number of images")
        p.add_argument("--split", default="apartments/train", help="scene split; held-out sets: apartments/test")
        p.add_argument("--seed", type=int, default=0)
        p.add_argument("--max-scenes", type=int, default=None, help="use only this many scenes of the split")
        p.add_argument("--overwrite", action="store_true", help="replace an existing, different set at --out")
        p.add_argument("--quiet", action="store_true", help="no progress bar")
        if name == "ava-like":
            p.add_argument("--size", type=int, default=128, help="square image side (px)")
            p.set_defaults(fn=cmd_data_ava)
        else:
            p.add_argument("--width", type=int, default=192)
            p.add_argument("--height", type=int, default=144)
            p.add_argument("--hfov", type=float, default=115.0, help="horizontal field of view of the wide render")
            p.add_argument("--crops", type=int, default=24)
            p.add_argument("--annotators", type=int, default=6)
            p.set_defaults(fn=cmd_data_cpc)

    bk = sub.add_parser("bank", help="view banks and local thresholds").add_subparsers(dest="sub", required=True)
    bb = bk.add_parser("build", help="build (or reuse) the view banks of a split with the aesthetic model")
    bb.add_argument("--split", default="apartments/train")
    bb.add_argument("--n", type=int, default=2000, help="views per scene (paper: 2000)")
    bb.add_argument("--cache", default="runs/banks")
    bb.add_argument("--weights", default=str(_default_weights()))
    bb.add_argument("--max-scenes", type=int, default=None)
    bb.add_argument("--quiet", action="store_true")
    bb.set_defaults(fn=cmd_bank_build)

    tr = sub.add_parser("train", help="train the AutoPhoto agent (RecurrentPPO on the batched env)")
    tr.add_argument("--preset", choices=["cpu", "paper"], default="cpu")
    tr.add_argument("--out", required=True)
    tr.add_argument("--steps", type=int, default=None, help="override the preset's total steps")
    tr.add_argument("--seed", type=int, default=None)
    tr.add_argument("--resume", action="store_true", help="continue from OUT/checkpoints/latest.zip")
    tr.add_argument("--weights", default=None, help="aesthetic model (default: the shipped weights)")
    tr.add_argument("--bank-cache", default="runs/banks")
    tr.add_argument("--device", default="auto")
    tr.add_argument("--features", choices=["multi", "last"], default=None, help="last: the w/o multi-layer ablation")
    tr.add_argument("--n-actions", type=int, choices=[9, 5], default=None, help="5: the w/o 10/90 rotations ablation")
    tr.add_argument("--no-lstm", action="store_true", help="ablation: MLP policy")
    tr.add_argument("--no-score-diff", action="store_true", help="ablation: no score-difference reward")
    tr.add_argument("--no-exploration", action="store_true", help="ablation: no exploration bonus")
    tr.set_defaults(fn=cmd_train)

    im = sub.add_parser("imitation", help="the Imitation Learning baseline").add_subparsers(dest="sub", required=True)
    it = im.add_parser("train", help="Greedy demonstrations that beat tau, then behaviour cloning (resumable)")
    it.add_argument("--preset", choices=["cpu", "paper"], default="cpu")
    it.add_argument("--out", required=True)
    it.add_argument("--demos", type=int, default=None, help="override the preset's number of demonstrations")
    it.add_argument("--epochs", type=int, default=None)
    it.add_argument("--weights", default=None, help="aesthetic model (default: the shipped weights)")
    it.add_argument("--bank-cache", default="runs/banks")
    it.set_defaults(fn=cmd_imitation_train)

    def eval_common(p, episodes: int):
        p.add_argument("--split", action="append", default=None,
                       help="scene split (repeatable; default apartments/test); or --family/--seeds")
        p.add_argument("--family", type=_family, default=None)
        p.add_argument("--seeds", type=_seeds, default=None, help="e.g. 1000-1004")
        p.add_argument("--episodes-per-scene", type=int, default=episodes)
        p.add_argument("--seed", type=int, default=0, help="seed of the start states")
        p.add_argument("--budget-limit", type=int, default=16, help="baselines' budget (paper: 16)")
        p.add_argument("--agent", default=None, help="PPO agent zip (default: the shipped agent)")
        p.add_argument("--imitation", default=None, help="imitation policy (default: the shipped one)")
        p.add_argument("--deterministic", action="store_true", help="learned agents act greedily (default: sample)")
        p.add_argument("--bank-cache", default="runs/banks")
        p.add_argument("--n-envs", type=int, default=8)
        p.add_argument("--checkpoint", default=None, help="resumable partial results (PATH.<rule>.json)")
        p.add_argument("--json", default=None)

    ev2 = sub.add_parser("evaluate", help="Table II: every method from the same seeded starts")
    ev2.add_argument("--methods", default="autophoto,random,rule-of-thirds,greedy,keyframe,imitation")
    ev2.add_argument("--budget", choices=["moves", "actions", "both"], default="both",
                     help="baselines' budget rule: 16 effective moves (probes free) or 16 actions in all")
    ev2.add_argument("--figures", default=None, help="folder for the Table II bar chart and episode lengths")
    ev2.add_argument("--record-cards", action="store_true",
                     help="write each learned method's Table II into the card beside its artifact")
    eval_common(ev2, 100)
    ev2.set_defaults(fn=cmd_evaluate)
    st = sub.add_parser("study", help="simulated preference study: initial view vs captured photo")
    st.add_argument("--method", default="autophoto")
    st.add_argument("--results", default=None, help="an evaluate --json file to take the episodes from")
    st.add_argument("--photos", type=int, default=64, help="pairs shown (paper: 64 photos)")
    st.add_argument("--participants", type=int, default=46)
    st.add_argument("--record-card", action="store_true", help="write the result into the method's artifact card")
    eval_common(st, 4)
    st.set_defaults(fn=cmd_study)
    cp = sub.add_parser("capture", aliases=["demo"],
                        help="the main job: the agent photographs a scene; pictures and a replay")
    cp.add_argument("--family", type=_family, default="lofts")
    cp.add_argument("--seed", type=int, default=2003)
    cp.add_argument("--out", default="out/capture")
    cp.add_argument("--start", type=int, default=0, help="index into the scene's seeded start states")
    cp.add_argument("--start-seed", type=int, default=0, help="seed of the start states (as in evaluate)")
    cp.add_argument("--pose", default=None, help="explicit start pose x,y,yaw instead of --start")
    cp.add_argument("--method", default="autophoto", help="autophoto or imitation")
    cp.add_argument("--agent", default=None)
    cp.add_argument("--imitation", default=None)
    cp.add_argument("--deterministic", action="store_true")
    cp.add_argument("--bank-cache", default="runs/banks")
    cp.add_argument("--photo-size", type=int, default=512)
    cp.add_argument("--no-html", action="store_true")
    cp.set_defaults(fn=cmd_capture)

    d = sub.add_parser("tour", help="a scene's random tour: filmstrip, map, gallery and a meshcat HTML")
    d.add_argument("--out", default="out/demo")
    d.add_argument("--family", type=_family, default="apartments")
    d.add_argument("--seed", type=int, default=3)
    d.add_argument("--steps", type=int, default=23)
    d.set_defaults(fn=cmd_tour)
    return ap


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv  # what cards record as the command
    try:
        return int(args.fn(args) or 0)
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        print(f"autophoto: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
