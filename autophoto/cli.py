"""The ``autophoto`` command.

    autophoto scenes gallery --family apartments --seeds 0-7 --out gallery.png
    autophoto scenes show --family lofts --seed 2003 --html out.html
    autophoto scenes info --family apartments --seed 3
    autophoto bench render
    autophoto tour --out out/tour
    autophoto train --preset cpu --out runs/agent-cpu [--resume]
    autophoto evaluate --split apartments/test --split lofts/test --json out.json
    autophoto study --split lofts/test --json study.json
    autophoto study serve --results T2.json --db study.sqlite      # the study with people, in a browser
    autophoto study analyze --db study.sqlite --json study.json
    autophoto capture --family lofts --seed 2003 --out out/capture
    autophoto reproduce --plan                                     # the whole chain (make reproduce)

The commands that build environments (train, evaluate, study, imitation train, capture) take
``--set KEY=VALUE`` (repeatable) for any field of :class:`~autophoto.env.config.EnvConfig` (and
``reward.<field>`` of its RewardConfig), parsed by the field's type: the option is generated
from the dataclass (:mod:`autophoto.env.settings`), so a new field needs no code here.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
from pathlib import Path

from ._io import load_card
from .constants import DEMO_FAMILY, DEMO_SEED, DEMO_START, MAX_EPISODE_ACTIONS, MAX_SEED
from .errors import AutoPhotoError, InputError, MissingFileError
from .paths import BANK_CACHE


def _weights_of(args) -> str:
    """``--weights``, or the shipped aesthetic model."""
    from .paths import shipped

    return args.weights or str(shipped("aesthetic"))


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


def _split(value: str) -> str:
    """An argparse type: a split name or 'family/seeds', checked (the text is kept)."""
    from .world.scenes import split_scenes

    try:
        split_scenes(value)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return value


def _number(kind, lo=None, hi=None):
    """An argparse type: a ``kind`` (int or float) in [lo, hi]; the error states the range, and
    argparse prefixes the flag the user typed ('argument --n: must be an integer >= 2, got 1')."""
    noun = "an integer" if kind is int else "a number"
    bound = (f" in [{lo}, {hi}]" if lo is not None and hi is not None else f" >= {lo}" if lo is not None
             else f" <= {hi}" if hi is not None else "")

    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            v = None
        if v is None or v != v or (lo is not None and v < lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be {noun}{bound}, got {text!r}")
        return v

    parse.__name__ = noun
    return parse


def _int_range(lo=None, hi=None):
    return _number(int, lo, hi)


def _float_range(lo=None, hi=None):
    return _number(float, lo, hi)


SEED = _int_range(0, MAX_SEED)  # every seed of the project is an integer in [0, MAX_SEED]
IMAGE_SIDE = _int_range(8, 4096)  # what the renderer accepts (pixels a side)
N_ENVS = _int_range(1, 256)
MAX_WALK_STEPS = 10_000
EVAL_OUTPUTS = (("--bank-cache", "dir"), ("--checkpoint", "prefix"), ("--json", "file"))


def _join_pose(argv: list[str]) -> list[str]:
    """``--pose -1,-1,0`` -> ``--pose=-1,-1,0``: argparse would take the negative value for an option."""
    out = list(argv)
    for i, a in enumerate(out[:-1]):
        if a == "--pose" and out[i + 1].startswith("-"):
            out[i:i + 2] = [f"--pose={out[i + 1]}"]
            break
    return out


def _setting(text: str) -> tuple:
    """An argparse type: ``KEY=VALUE`` -> ``(key, value)``, KEY a field of EnvConfig (or
    ``reward.<field>``), VALUE parsed by the field's type; the error names the key, the keys and
    the form (:func:`autophoto.env.settings.parse_assignment`)."""
    from .env.settings import SettingError, parse_assignment

    try:
        return parse_assignment(text)
    except SettingError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


_setting.__name__ = "KEY=VALUE"


def _add_settings(p, example: str) -> None:
    """``--set KEY=VALUE`` (repeatable) on a command that builds environments."""
    from .env.settings import describe_keys

    p.add_argument("--set", dest="settings", action="append", type=_setting, default=[], metavar="KEY=VALUE",
                   help=f"an environment setting, repeatable (e.g. {example}): KEY is a field of EnvConfig or "
                        f"reward.<field> of its RewardConfig, VALUE is parsed by the field's type (booleans 1/0, "
                        f"none for an optional field, JSON for a list or object). Keys: {describe_keys()}")


def _settings(args) -> dict:
    """The ``--set`` settings of a command, ``{key: value}`` (a later one wins)."""
    return dict(getattr(args, "settings", None) or [])


def _parse_pose(text: str) -> tuple[float, float, float]:
    import math

    try:
        pose = tuple(float(v) for v in text.split(","))
    except ValueError:
        pose = ()
    if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
        raise InputError(f"--pose must be x,y,yaw (metres, metres, degrees; finite numbers), got {text!r}")
    return pose


# ------------------------------------------------------------------------------ paths, checked first
def _nearest_existing(path: Path) -> Path:
    """The nearest existing ancestor of ``path`` (or itself)."""
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _why_not_writable(path: Path, kind: str) -> str | None:
    """Why ``path`` cannot be written as a ``kind`` ('file' or 'dir'), or None when it can (nothing is created)."""
    if path.is_dir() and kind == "file":
        return "is a folder; give a file name"
    if path.exists() and not path.is_dir() and kind == "dir":
        return "is a file, not a folder"
    if path.exists():
        return None if os.access(path, os.W_OK) else "no write permission"
    base = _nearest_existing(path)
    if not base.is_dir():
        return f"cannot be created: {base} is a file, not a folder"
    if not os.access(base, os.W_OK | os.X_OK):
        return f"cannot be created: no write permission in {base}"
    return None


def _check_out(value, flag: str, kind: str) -> None:
    """Raise ``ValueError('--out PATH: why')`` when an output path cannot be written."""
    path = Path(value).expanduser()
    if kind == "image":
        from matplotlib.backend_bases import FigureCanvasBase

        if not path.is_dir() and path.suffix.lstrip(".").lower() not in FigureCanvasBase.get_supported_filetypes():
            what = f"unknown image type {path.suffix!r}" if path.suffix else "no image extension"
            raise InputError(f"{flag} {value}: {what}; end the name in .png, .pdf, .svg or .jpg")
        kind = "file"
    elif kind == "prefix":  # --checkpoint PATH writes PATH.<rule>.json
        path, kind = Path(f"{path}.moves.json"), "file"
    try:
        why = _why_not_writable(path, kind)
    except OSError as e:  # a name too long, a loop of links...
        why = e.strerror or str(e)
    if why:
        raise InputError(f"{flag} {value}: {why}")


def _check_outputs(args) -> None:
    """Check every output path a command declared (``outputs``) before it does any work."""
    for flag, kind in getattr(args, "outputs", ()):
        value = getattr(args, flag.lstrip("-").replace("-", "_"), None)
        if value:
            _check_out(value, flag, kind)


# ------------------------------------------------------------------------------ input artifacts, checked first
def _check_card(card: Path) -> None:
    """A card that can take recorded metrics: a JSON object whose ``metrics`` (if any) is an object."""
    c = load_card(card)
    if not isinstance(c.get("metrics", {}), dict):
        raise InputError(f"{card}: its 'metrics' must be an object (name -> value), got a "
                         f"{type(c['metrics']).__name__}; fix or delete that entry, or drop the recording flag")


def _study_results(path, methods) -> dict:
    """An ``evaluate --json`` file checked (:func:`autophoto.evaluation.results.read_results`) to
    hold the episodes of ``methods``, every pose inside its scene: before any photograph is rendered."""
    from .evaluation.results import check_poses_in_scenes, read_results

    res = read_results(path, methods)
    check_poses_in_scenes(res, methods, str(path))
    return res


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


def cmd_bench_train(args) -> int:
    from .bench import bench_learner, bench_train, format_train

    if args.learner_only:
        r = bench_learner(steps=args.steps, threads=args.threads)
        print(f"learner alone (the cpu recipe on environments that cost nothing, {r['threads']} torch thread(s)): "
              f"{r['steps_per_s']:.1f} steps/s, {r['iteration_s']:.2f} s per iteration of {r['iteration_steps']} steps")
        return 0

    print(format_train(bench_train(tuple(args.layouts), steps=args.steps, threads=args.threads,
                                   n_scenes=args.n_scenes, bank_cache=args.bank_cache, bank_size=args.bank_size,
                                   weights=args.weights, progress=not args.quiet,
                                   env_workers=tuple(args.env_workers) if args.env_workers else None)))
    return 0


def cmd_bench_decide(args) -> int:
    from .bench import bench_decide, format_decide

    print(format_decide(bench_decide(args.family, args.seed, n_frames=args.frames, min_time=args.min_time,
                                     threads=args.threads)))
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
                       threads=args.threads, overwrite=args.overwrite, lr=args.lr,
                       warmup=args.warmup, init=args.init)
    for mode, r in res.items():
        state = "done" if r.iterations >= (args.iterations or r.iterations) and r.weights.exists() else "interrupted"
        print(f"{mode}: {r.iterations} iterations, {r.wall_s / 60:.1f} min, {state}: {r.weights.resolve()}")
    return 0


def cmd_aes_ablate_loss(args) -> int:
    from .aesthetics.loss_ablation import LossAblationConfig, loss_ablation, loss_ablation_markdown

    cfg = LossAblationConfig(preset=args.preset, iterations=args.iterations, seed=args.seed)
    res = loss_ablation(cfg, args.out, data_root=args.data, only=args.only, resume=args.resume,
                        command="autophoto " + " ".join(args.argv))
    for split in cfg.splits:
        print(f"## Table I on {split}\n{loss_ablation_markdown(res, split)}\n")
    print(f"json: {(Path(args.out) / 'loss_ablation.json').resolve()}")
    return 0


def cmd_aes_evaluate(args) -> int:
    from .aesthetics.evaluate import format_table, write_json
    from .aesthetics.model import load_weights
    from .aesthetics.recipe import evaluate_weights

    weights = {"ours": _weights_of(args)}
    if args.ven:
        weights = {"VEN-like": args.ven, **weights}
    for w in weights.values():  # a missing or corrupt file fails now, not after the held-out sets are made
        load_weights(w)
    res = evaluate_weights(weights, args.data, preset=args.preset, pixel_baseline=not args.no_pixel_baseline,
                           split=args.split)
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
    if args.no_lstm:
        over["lstm"] = False
    env = {k: getattr(args, k) for k in ("features", "n_actions") if getattr(args, k) is not None}
    for flag, key in (("no_score_diff", "reward.score_diff"), ("no_exploration", "reward.exploration")):
        if getattr(args, flag):
            env[key] = False
    if args.init_from is not None:
        over["init_from"] = args.init_from
    if args.env_workers is not None:
        over["env_workers"] = args.env_workers
    # --set KEY=VALUE (EnvConfig's keys) and the env's flags go to cfg.env (checked now)
    cfg = ppo.preset(args.preset, env={**env, **_settings(args)}, **over)
    scorer = None
    if args.weights:
        from .aesthetics.model import Scorer, load_weights

        scorer = Scorer(load_weights(args.weights))
    model, state = ppo.train(cfg, args.out, resume=args.resume, scorer=scorer, bank_cache=args.bank_cache,
                             device=args.device, overwrite=args.overwrite, placement=_placement(args))
    print(f"trained {model.num_timesteps} steps in {state['wall_s'] / 60:.1f} min -> {Path(args.out) / 'final.pt'}")
    return 0


def _placement(args):
    """Where ``train``'s env workers run (--ray, --worker-cpus, --worker-gpus); None: as always."""
    if args.ray is None and args.worker_cpus is None and not args.worker_gpus:
        return None
    from .env.workers import Placement

    return Placement(ray=args.ray, cpus=args.worker_cpus, gpus=args.worker_gpus)


def _check_eval_settings(args) -> None:
    """A bad ``--set`` of evaluate / study fails now, before any agent is loaded or episode run."""
    from .evaluation.protocol import protocol_env

    if _settings(args):
        protocol_env(args.bank_cache, env_kwargs=_settings(args))


def _eval_scenes(args) -> list:
    from .evaluation.protocol import scene_keys

    if args.family is not None or args.seeds is not None:
        if args.family is None or args.seeds is None:
            raise InputError("give --family and --seeds together (or --split)")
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
        config = P.eval_config(scenes, _settings(args), episodes_per_scene=args.episodes_per_scene, seed=args.seed,
                               budget_rule=rule, budget_limit=args.budget_limit, n_envs=args.n_envs)
        by_rule[rule] = P.evaluate(methods, config=config, bank_cache=args.bank_cache, checkpoint=ck,
                                   scorer=_eval_scorer(args))
    return P.combine_budget_rules(by_rule) if len(by_rule) > 1 else next(iter(by_rule.values()))


_SCORERS: dict = {}  # weights path -> Scorer, loaded once a process


def _eval_scorer(args):
    """The aesthetic model of an evaluation (``--weights``; None: the shipped one), loaded once."""
    path = getattr(args, "weights", None)
    if path is None:
        return None
    if path not in _SCORERS:
        from .aesthetics.model import Scorer, load_weights

        _SCORERS[path] = Scorer(load_weights(path))
    return _SCORERS[path]


RECORD_FLAGS = ("--record-cards", "--record-card", "--into-package", "--record-nonstandard")


def _invocation(args, drop=RECORD_FLAGS) -> str:
    """The command line that is running, as a card records it (without the recording flags)."""
    return " ".join(["autophoto"] + [a for a in getattr(args, "argv", sys.argv[1:]) if a not in drop])


def _artifact_card(method: str, args) -> Path:
    """The JSON card beside the artifact a learned method was loaded from."""
    from .paths import shipped

    mine = args.agent if method == "autophoto" else args.imitation
    path = Path(mine or shipped("agent" if method == "autophoto" else "imitation"))
    card = path.with_suffix(".json")
    if not card.exists():
        raise MissingFileError(f"{card}: no card beside {path} to record the metrics in; write one first or drop "
                               "--record-cards")
    return card


def _record_targets(args, methods, config) -> dict:
    """``{method: card}`` of the learned ``methods``, each checked (before any work) to accept the
    protocol ``config`` (see :func:`autophoto.evaluation.protocol.check_card_record`)."""
    from .evaluation.methods import is_learned
    from .evaluation.protocol import check_card_record

    cards = {m: _artifact_card(m, args) for m in methods if is_learned(m)}
    for card in cards.values():
        _check_card(card)  # a broken card or one whose metrics is not an object: said now, naming the file
        check_card_record(card, config, into_package=args.into_package, nonstandard=args.record_nonstandard)
    return cards


def _protocol_of(args, scenes) -> dict:
    from .evaluation.protocol import protocol_env

    return {"scenes": [list(k) for k in scenes], "episodes_per_scene": args.episodes_per_scene,
            "seed": args.seed, "env_kwargs": protocol_env(args.bank_cache, env_kwargs=_settings(args))[1]}


def cmd_evaluate(args) -> int:
    from .evaluation import protocol as P
    from .evaluation.methods import known_methods

    names = [m.strip() for m in args.methods.split(",") if m.strip()]
    known = known_methods()
    bad = [m for m in names if P.canonical_method(m) not in known]
    if bad:
        raise InputError(f"unknown method(s) {', '.join(bad)}; known methods: {', '.join(known)}")
    names = [P.canonical_method(m) for m in names]
    _check_eval_settings(args)
    scenes = _eval_scenes(args)
    cards = _record_targets(args, names, _protocol_of(args, scenes)) if args.record_cards else {}
    res = _run_evaluation(args, names, scenes)
    if args.json:
        P.save_results(res, args.json)
    print(P.table2_markdown(res))
    print("Where the captures are (distance from the start; success against the scene-wide threshold, mean + std "
          "of the whole home's bank):\n")
    print(P.table2_places_markdown(res))
    if args.figures:
        from .viz.evaluation import episode_length_hist, table2_bars
        from .viz.figures import save_figure

        out = Path(args.figures)
        save_figure(table2_bars(res), out / "table2.png")
        save_figure(episode_length_hist(res), out / "episode_lengths.png")
        print(f"figures in {out.resolve()}")
    if args.json:
        print(f"results: {Path(args.json).resolve()}")
    if cards:
        from .agents.ppo import record_metrics

        for m, card in cards.items():
            record_metrics(card, {"table2": P.card_table2(res, m, _invocation(args))})
            print(f"recorded {m}'s Table II in {card}")
    return 0


def cmd_study(args) -> int:
    from .evaluation import protocol as P
    from .evaluation.study import format_study, pairs_from_records, preference_study

    method = P.canonical_method(args.method)
    _check_eval_settings(args)
    res = None
    if args.results:
        res = _study_results(args.results, [method])
    card = None
    if args.record_card:
        from .evaluation.methods import is_learned

        if not is_learned(method):
            raise InputError(f"--record-card records into a learned method's card; {method!r} has none")
        config = res["config"] if res is not None else _protocol_of(args, _eval_scenes(args))
        card = _record_targets(args, [method], config)[method]
    if res is None:
        args.budget = "moves"
        res = _run_evaluation(args, [method], _eval_scenes(args))
    pairs = pairs_from_records(res["episodes"][method], n=args.photos, seed=args.seed)
    out = preference_study(pairs, n_participants=args.participants, seed=args.seed)
    out["method"], out["scenes"] = method, res["config"]["scenes"]
    print(format_study(out))
    if args.json:
        from .runs import write_text

        write_text(Path(args.json), json.dumps(out, indent=1, default=str))
        print(f"results: {Path(args.json).resolve()}")
    if card is not None:
        from .agents.ppo import record_metrics

        keep = ("mean", "se", "n_judgements", "n_kept", "t", "p")
        record_metrics(card, {"preference_study": {**{k: out.get(k) for k in keep}, "command": _invocation(args)}})
        print(f"recorded the study in {card}")
    return 0


# ------------------------------------------------------------------------------ the study with people (web)
STUDY_WORDS = ("serve", "simulate", "analyze")


def _study_word_first(args) -> None:
    """``autophoto study serve ...``: the word comes right after ``study`` (an option before it would be
    one of the simulated study's, silently dropped)."""
    argv = list(getattr(args, "argv", []))
    if argv[:2] != ["study", args.study_command]:
        raise InputError(f"put `{args.study_command}` right after `study`: autophoto study {args.study_command} "
                         f"[options] (the options before it are the simulated study's)")


def _web_methods(args) -> list[str] | None:
    from .evaluation.protocol import canonical_method

    if args.methods is None:
        return None
    names = [canonical_method(m.strip()) for m in args.methods.split(",") if m.strip()]
    if not names or len(set(names)) != len(names):
        raise InputError(f"--methods {args.methods!r}: give one or more distinct method names, e.g. autophoto,imitation")
    return names


def _check_web_study(args):
    """``(results or None, methods or None)`` of serve / simulate, every input checked (the results
    file and each method's episodes; a ``--db`` that is not a study database; no ``--results`` for a
    database that does not exist) before any port is bound or photograph rendered."""
    from .evaluation.studyweb.store import DEFAULTS, check_servable, read_meta

    methods = _web_methods(args)
    res = None
    if args.results:
        res = _study_results(args.results, list(methods or DEFAULTS["methods"]))
    if Path(args.db).exists():
        check_servable(args.db, read_meta(args.db))
    elif res is None:
        raise MissingFileError(f"--db {args.db}: no study database there; give --results T2.json (an `autophoto "
                               f"evaluate --json` file) to make one")
    return res, methods


def _prepare_web_study(args, checked, progress=print) -> dict:
    """The study database of ``--db``, made from ``--results`` when it does not exist (its photographs
    rendered once), or opened when its stored inputs match (refused otherwise, before any rendering)."""
    from .evaluation.studyweb.store import prepare_study

    res, methods = checked
    return prepare_study(args.db, res, args.results, methods=methods, photos=args.photos, seed=args.seed,
                         photo_size=args.photo_size, progress=progress)


def cmd_study_serve(args) -> int:
    from .evaluation.studyweb.app import make_app
    from .evaluation.studyweb.server import (
        bind,
        is_loopback,
        make_server,
        served_hosts,
        tie_to_parent,
        url_of,
    )

    _study_word_first(args)
    checked = _check_web_study(args)
    sock = bind(args.host, args.port)  # a port in use fails now, before any photograph is rendered
    try:
        if not is_loopback(sock):
            print(f"autophoto: warning: --host {args.host}: the study is open to every machine that can reach this "
                  "address (anyone on the network can take it and add answers); the default 127.0.0.1 keeps it "
                  "on this machine", file=sys.stderr, flush=True)
        meta = _prepare_web_study(args, checked)
        server = make_server(make_app(args.db, hosts=served_hosts(args.host)),
                             log_level="warning" if args.quiet else "info", access_log=not args.quiet)
        if args.parent_pid is not None:
            tie_to_parent(args.parent_pid, server)
        url = url_of(sock)
        print(f"serving the study on {url} ({meta['n_pairs']} pairs + {meta['n_sentinels']} sentinels "
              f"per participant; judgements in {Path(args.db).resolve()}); Ctrl-C to stop", flush=True)
        print(f"next participant at the same browser: open {url}new (ends the browser's session and shows the "
              "consent page)", flush=True)
        server.run(sockets=[sock])
    finally:
        sock.close()
    return 0


def cmd_study_simulate(args) -> int:
    from .evaluation.studyweb.simulation import simulate

    _study_word_first(args)
    _prepare_web_study(args, _check_web_study(args))
    people = simulate(args.db, args.participants, careless_rate=args.careless_rate, concurrency=args.concurrency)
    n = sum(len(p["answers"]) for p in people)
    print(f"{len(people)} simulated participants gave {n} answers through the study's HTTP endpoints; "
          f"read them with: autophoto study analyze --db {args.db}")
    return 0


def cmd_study_analyze(args) -> int:
    from .evaluation.studyweb.analysis import (
        analyze,
        completion_codes,
        find_code,
        format_analysis,
        format_codes,
        judgements_csv,
    )

    _study_word_first(args)
    res = analyze(args.db, min_median_ms=1000.0 * args.min_median_s, include_partial=args.include_partial)
    if args.code is not None:
        found = find_code(res, args.code)
        if found is None:
            raise InputError(f"--code {args.code}: no participant of {args.db} finished with this completion code "
                             "(`autophoto study analyze --codes` lists them)")
        print(format_codes([found]))
    elif args.codes:
        print(format_codes(completion_codes(res)))
    else:
        print(format_analysis(res))
    if args.json:
        from .runs import write_text

        write_text(Path(args.json), json.dumps({k: v for k, v in res.items() if k != "judgements"}, indent=1,
                                               default=str))
        print(f"results: {Path(args.json).resolve()}")
    if args.csv:
        from .runs import write_text

        write_text(Path(args.csv), judgements_csv(res))
        print(f"judgements: {Path(args.csv).resolve()}")
    return 0


def cmd_capture(args) -> int:
    from .agents.ppo import load_agent
    from .evaluation.capture import check_start_pose, env_config
    from .evaluation.methods import make_method
    from .viz.capture import capture

    pose = _parse_pose(args.pose) if args.pose else None
    env_config(args.family, args.seed, bank_cache=args.bank_cache, env_kwargs=_settings(args))  # a bad --set: now
    if pose is not None:  # a pose outside the scene: now, before the agent is loaded
        check_start_pose(args.family, args.seed, pose)
    if args.method == "autophoto":
        agent = load_agent(args.agent, deterministic=args.deterministic)
    else:
        agent = make_method(args.method, agent=args.agent, imitation=args.imitation, deterministic=args.deterministic)
        if not hasattr(agent, "act"):
            raise InputError(f"capture runs a learned agent (autophoto or imitation), not {args.method!r}")
    res = capture(args.family, args.seed, args.out, agent=agent, start=args.start, start_seed=args.start_seed,
                  pose=pose, bank_cache=args.bank_cache, photo_size=args.photo_size, html=not args.no_html,
                  video=not args.no_video, env_kwargs=_settings(args))
    verdict = "beats" if res["success"] else "does not beat"
    print(f"{res['scene']}: {res['agent']} took {res['steps']} actions; score {res['initial_score']:.3f} -> "
          f"{res['final_score']:.3f}, which {verdict} the local threshold tau = {res['tau']:.3f}")
    for label, p in res["files"].items():
        print(f"{label:10s} {Path(p).resolve()}")
    return 0


def _refuse_existing(path, flag: str = "--out") -> None:
    if Path(path).exists():
        raise InputError(f"{flag} {path} exists; choose another path or delete it first (nothing is overwritten)")


def cmd_agent_export(args) -> int:
    from .agents.ppo import export_sb3

    _refuse_existing(args.out)
    out = export_sb3(args.agent, args.out)
    print(f"SB3 zip for RecurrentPPO.load: {Path(out).resolve()} (autophoto itself reads agent files, not zips)")
    return 0


def cmd_agent_import(args) -> int:
    from .agents.network import read_sb3_policy, save_agent_file

    _refuse_existing(args.out)
    out = save_agent_file(read_sb3_policy(args.zip), args.out, scorer_hash=args.scorer_hash)
    print(f"agent file (tensors + JSON spec): {Path(out).resolve()}")
    return 0


def cmd_imitation_train(args) -> int:
    from .agents.imitation import imitation_recipe

    over = {}
    if args.demos is not None:
        over["n_demos"] = args.demos
    if args.epochs is not None:
        over["epochs"] = args.epochs
    if _settings(args):  # the recipe's env (checked before any demonstration is recorded)
        over["env"] = _settings(args)
    scorer = None
    if args.weights:
        from .aesthetics.model import Scorer, load_weights

        scorer = Scorer(load_weights(args.weights))
    from .env.settings import format_assignment

    cmd = f"autophoto imitation train --preset {args.preset} --out {args.out}" + "".join(
        f" --set {format_assignment(k, v)}" for k, v in _settings(args).items())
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
    scorer = Scorer(load_weights(_weights_of(args)))
    print("| scene | views | scene mean | scene std | beat tau (knn) | beat tau (radius 2 m) |\n|---|---|---|---|---|---|")
    for seed in seeds:
        bank = build_bank(make_scene(family, seed), scorer.score, scorer.hash, n=args.n, cache_dir=args.cache,
                          progress=not args.quiet)
        k = min(TAU_K, len(bank))  # a bank smaller than the paper's K uses all its samples
        print(f"| {bank.scene} | {len(bank)} | {bank.scene_mean:.3f} | {bank.scene_std:.3f} | "
              f"{100 * beat_rate(bank, k=k):.1f} % | {100 * beat_rate(bank, rule='radius', k=k):.1f} % |", flush=True)
    return 0


def cmd_bank_levels(args) -> int:
    from .aesthetics.model import Scorer, load_weights
    from .env.levels import format_levels, score_levels, summarise_levels
    from .runs import write_json
    from .world.scenes import split_seeds

    scorer = Scorer(load_weights(_weights_of(args)))
    rows = []
    for split in args.split:
        family, seeds = split_seeds(split)
        seeds = seeds[: args.max_scenes] if args.max_scenes else seeds
        for r in score_levels([(family, s) for s in seeds], scorer, n=args.n, cache_dir=args.cache,
                              progress=not args.quiet):
            rows.append({"split": split, **r})
    for by in args.by or ("split", "split+mood"):
        print(format_levels(summarise_levels(rows, by=tuple(by.split("+")))) + "\n")
    if args.json:
        print(f"json: {write_json(args.json, {'n': args.n, 'weights': _weights_of(args), 'rows': rows}).resolve()}")
    return 0


# the held-out splits of aesthetics.recipe.HELDOUT_SPLITS (importing it would import torch for --help;
# tests/test_cli_inputs.py checks the two agree)
HELDOUT_CHOICES = ("val", "test", "lofts")


def _add_scenes(sub) -> None:
    """``autophoto scenes``: generate, inspect and show scenes."""
    sc = sub.add_parser("scenes", help="generate, inspect and show scenes").add_subparsers(dest="sub", required=True)
    g = sc.add_parser("gallery", help="a grid of random views per scene plus its top-down map (PNG)")
    g.add_argument("--family", type=_family, default="apartments")
    g.add_argument("--seeds", type=_seeds, default=_seeds("0-7"))
    g.add_argument("--out", default="gallery.png")
    g.add_argument("--views", type=_int_range(1, 64), default=4)
    g.add_argument("--size", type=IMAGE_SIDE, default=160)
    g.add_argument("--view-seed", type=SEED, default=0)
    g.add_argument("--pick", choices=["furnished", "random"], default="furnished",
                   help="furnished: the most furnished non-close-up views of 3x as many random poses; random: the first draws")
    g.set_defaults(fn=cmd_gallery, outputs=(("--out", "image"),))
    s = sc.add_parser("show", help="a standalone meshcat HTML of a scene with a random walk")
    s.add_argument("--family", type=_family, default="lofts")
    s.add_argument("--seed", type=SEED, default=2003)
    s.add_argument("--html", default="scene.html")
    s.add_argument("--steps", type=_int_range(0, MAX_WALK_STEPS), default=40)
    s.add_argument("--walk-seed", type=SEED, default=0)
    s.add_argument("--textures", action="store_true", help="upload textures (much larger HTML)")
    s.set_defaults(fn=cmd_show, outputs=(("--html", "file"),))
    i = sc.add_parser("info", help="rooms, furniture and navigable area of a scene")
    i.add_argument("--family", type=_family, default="apartments")
    i.add_argument("--seed", type=SEED, default=0)
    i.add_argument("--json", action="store_true", help="print the full metadata as JSON")
    i.set_defaults(fn=cmd_info)


def _add_bench(sub) -> None:
    """``autophoto bench``: the benchmarks."""
    b = sub.add_parser("bench", help="benchmarks").add_subparsers(dest="sub", required=True)
    br = b.add_parser("render", help="frames/s of the renderer vs stock mujoco.Renderer quality")
    br.add_argument("--family", type=_family, default="apartments")
    br.add_argument("--seed", type=SEED, default=1)
    br.add_argument("--sizes", type=IMAGE_SIDE, nargs="+", default=[128, 224])
    br.add_argument("--min-time", type=_float_range(0.01, 3600), default=2.0, help="seconds per measurement")
    br.add_argument("--no-baseline", action="store_true")
    br.set_defaults(fn=cmd_bench_render)
    be = b.add_parser("env", help="env-steps/s: naive loop vs batched env (no cache / cache) vs bare CNN forward")
    be.add_argument("--n-envs", type=N_ENVS, default=8)
    be.add_argument("--steps", type=_int_range(1, 10**6), default=200, help="vector steps per configuration")
    be.add_argument("--split", default="apartments/train")
    be.add_argument("--n-scenes", type=_int_range(1, 1000), default=2, help="first scenes of the split to use")
    be.add_argument("--bank-size", type=_int_range(2, 100_000), default=200)
    be.add_argument("--bank-cache", default=BANK_CACHE)
    be.add_argument("--size", type=IMAGE_SIDE, default=128, help="rendered view size in pixels")
    be.add_argument("--cache-size", type=_int_range(0, 10**7), default=50_000)
    be.add_argument("--seed", type=SEED, default=0)
    be.set_defaults(fn=cmd_bench_env, outputs=(("--bank-cache", "dir"),))
    bd = b.add_parser("decide", help="ms per decision (frame -> action, batch 1) vs the env's step path")
    bd.add_argument("--family", type=_family, default="apartments")
    bd.add_argument("--seed", type=SEED, default=1)
    bd.add_argument("--frames", type=_int_range(1, 1000), default=16)
    bd.add_argument("--threads", type=_int_range(1, 256), default=1, help="torch threads (default 1)")
    bd.add_argument("--min-time", type=_float_range(0.01, 3600), default=2.0, help="seconds per measurement")
    bd.set_defaults(fn=cmd_bench_decide)
    bt = b.add_parser("train", help="training steps/s of the cpu recipe: one process with every thread vs W "
                                    "concurrent processes sharing them (how to run a grid's points)")
    lay = bt.add_mutually_exclusive_group()
    lay.add_argument("--layouts", type=_int_range(1, 256), nargs="+", default=[1, 2],
                     help="worker counts to compare; the first is the baseline")
    lay.add_argument("--env-workers", type=_int_range(1, 256), nargs="+", default=None, metavar="E",
                     help="instead: ONE run per count E, its environments over E env worker processes "
                          "(`autophoto train --env-workers`), every thread shared; the first is the baseline")
    lay.add_argument("--learner-only", action="store_true",
                     help="instead: steps/s of the learner alone (environments that cost nothing), what env "
                          "workers can at most bring a run to")
    bt.add_argument("--steps", type=_int_range(2048, 10**7), default=6144, help="training steps per worker")
    bt.add_argument("--threads", type=_int_range(1, 256), default=None, help="threads in all (default: the cores)")
    bt.add_argument("--n-scenes", type=_int_range(1, 1000), default=4, help="first training apartments to use")
    bt.add_argument("--bank-size", type=_int_range(2, 100_000), default=2000)
    bt.add_argument("--bank-cache", default=BANK_CACHE)
    bt.add_argument("--weights", default=None, help="aesthetic model (default: the shipped model)")
    bt.add_argument("--quiet", action="store_true")
    bt.set_defaults(fn=cmd_bench_train, outputs=(("--bank-cache", "dir"),))


def _add_aesthetics(sub) -> None:
    """``autophoto aesthetics``: train and evaluate the aesthetic model."""
    from .aesthetics.loss_ablation import LOSS_ABLATION_ITERS  # constants only

    ae = sub.add_parser("aesthetics", help="train and evaluate the aesthetic model").add_subparsers(
        dest="sub", required=True)
    at = ae.add_parser("train", help="generate the training sets, train ours and the VEN-like baseline")
    at.add_argument("--preset", choices=["cpu", "paper"], default="cpu")
    at.add_argument("--out", required=True)
    at.add_argument("--data", default=None, help="where the synthetic sets live (default OUT/data)")
    at.add_argument("--mode", choices=["both", "full", "ven"], default="both")
    at.add_argument("--iterations", type=_int_range(1, 10**8), default=None, help="override the recipe's iteration count")
    at.add_argument("--threads", type=_int_range(1, 1024), default=None, help="torch CPU threads")
    at.add_argument("--lr", type=_float_range(0.0, 1.0), default=None, help="override the recipe's peak learning rate")
    at.add_argument("--warmup", type=_int_range(0, 10**8), default=None, help="override the recipe's warm-up iterations")
    at.add_argument("--init", default=None,
                    help="start from this saved model's weights (fine-tuning), e.g. autophoto/weights/aesthetic-cpu.pt")
    at.add_argument("--resume", action="store_true", help="continue from OUT/*/checkpoint.pt")
    at.add_argument("--overwrite", action="store_true", help="delete the run already in OUT and train afresh")
    at.set_defaults(fn=cmd_aes_train, outputs=(("--out", "dir"), ("--data", "dir")))
    la = ae.add_parser("ablate-loss", help="the loss ablation: Table I of rank only, rank + sim, rank + expo, the "
                       "full loss and two other lambdas, each trained from scratch at one common budget")
    la.add_argument("--preset", choices=["cpu", "paper"], default="cpu")
    la.add_argument("--out", required=True)
    la.add_argument("--data", default=None, help="where the synthetic sets live (default OUT/data)")
    la.add_argument("--iterations", type=_int_range(1, 10**8), default=LOSS_ABLATION_ITERS,
                    help=f"every variant's budget (default {LOSS_ABLATION_ITERS})")
    la.add_argument("--seed", type=SEED, default=0)
    la.add_argument("--only", nargs="+", default=None, metavar="VARIANT", help="train these variants only")
    la.add_argument("--resume", action="store_true", help="continue the grid in OUT")
    la.set_defaults(fn=cmd_aes_ablate_loss, outputs=(("--out", "dir"), ("--data", "dir")))
    ev = ae.add_parser("evaluate", help="Table I on held-out sets (apartments/val, apartments/test or lofts/test)")
    ev.add_argument("--weights", default=None, help="our model (default: the shipped model)")
    ev.add_argument("--ven", default=None, help="VEN-like baseline weights to compare against")
    ev.add_argument("--data", default="runs/data", help="where the held-out sets are (generated when missing)")
    ev.add_argument("--preset", choices=["cpu", "paper"], default="cpu")
    ev.add_argument("--json", default=None)
    ev.add_argument("--no-pixel-baseline", action="store_true")
    ev.add_argument("--split", choices=HELDOUT_CHOICES, default="test",
                    help="val: apartments/val (make recipe choices here); test: apartments/test; lofts: lofts/test")
    ev.set_defaults(fn=cmd_aes_evaluate, outputs=(("--data", "dir"), ("--json", "file")))


def _add_data(sub) -> None:
    """``autophoto data``: the synthetic AVA-like and CPC-like sets."""
    da = sub.add_parser("data", help="synthetic AVA-like and CPC-like sets (rated by the simulated panel)"
                        ).add_subparsers(dest="sub", required=True)
    for name, helptext in (("ava-like", "rendered views with AVA-style vote counts (AVA.txt, tags.txt, images/)"),
                           ("cpc-like", "wide views with 24 scored crops each (images/, CollectedAnnotationsRaw/)")):
        p = da.add_parser(name, help=helptext)
        p.add_argument("--out", required=True)
        p.add_argument("--n", type=_int_range(1, 10**7), required=True, help="number of images")
        p.add_argument("--split", default="apartments/train", help="scene split; held-out sets: apartments/test")
        p.add_argument("--seed", type=SEED, default=0)
        p.add_argument("--max-scenes", type=_int_range(1), default=None, help="use only this many scenes of the split")
        p.add_argument("--overwrite", action="store_true", help="replace an existing, different set at --out")
        p.add_argument("--quiet", action="store_true", help="no progress bar")
        if name == "ava-like":
            p.add_argument("--size", type=_int_range(16, 1024), default=128, help="square image side (px)")
            p.set_defaults(fn=cmd_data_ava, outputs=(("--out", "dir"),))
        else:
            p.add_argument("--width", type=_int_range(32, 2048), default=192)
            p.add_argument("--height", type=_int_range(32, 2048), default=144)
            p.add_argument("--hfov", type=_float_range(30, 150), default=115.0, help="horizontal field of view of the wide render")
            p.add_argument("--crops", type=_int_range(2, 1000), default=24)
            p.add_argument("--annotators", type=_int_range(1, 1000), default=6)
            p.set_defaults(fn=cmd_data_cpc, outputs=(("--out", "dir"),))


def _add_bank(sub) -> None:
    """``autophoto bank``: view banks and local thresholds."""
    bk = sub.add_parser("bank", help="view banks and local thresholds").add_subparsers(dest="sub", required=True)
    bb = bk.add_parser("build", help="build (or reuse) the view banks of a split with the aesthetic model")
    bb.add_argument("--split", default="apartments/train")
    bb.add_argument("--n", type=_int_range(2, 100_000), default=2000, help="views per scene (paper: 2000)")
    bb.add_argument("--cache", default=BANK_CACHE)
    bb.add_argument("--weights", default=None, help="aesthetic model (default: the shipped model)")
    bb.add_argument("--max-scenes", type=_int_range(1), default=None)
    bb.add_argument("--quiet", action="store_true")
    bb.set_defaults(fn=cmd_bank_build, outputs=(("--cache", "dir"),))
    bl = bk.add_parser("levels", help="score levels: mean score and mean tau per scene, grouped by family, mood...")
    bl.add_argument("--split", action="append", required=True, help="a split (repeatable)")
    bl.add_argument("--n", type=_int_range(10, 100_000), default=500,
                    help="views per scene (tau's K scales with it: 25 of 500 as 100 of 2000)")
    bl.add_argument("--cache", default=BANK_CACHE)
    bl.add_argument("--weights", default=None, help="aesthetic model (default: the shipped model)")
    bl.add_argument("--max-scenes", type=_int_range(1), default=None)
    bl.add_argument("--by", action="append", default=None,
                    help="group by a row key or keys joined by + (default: split, split+mood)")
    bl.add_argument("--json", default=None)
    bl.add_argument("--quiet", action="store_true")
    bl.set_defaults(fn=cmd_bank_levels, outputs=(("--cache", "dir"), ("--json", "file")))


def _add_train(sub) -> None:
    """``autophoto train``: the AutoPhoto agent."""
    tr = sub.add_parser("train", help="train the AutoPhoto agent (RecurrentPPO on the batched env)")
    tr.add_argument("--preset", choices=["cpu", "paper-cpu", "paper"], default="cpu",
                    help="cpu: 32 training homes, 400k steps; paper-cpu: every training home and the paper's 1.5 M "
                         "steps with the cpu update, a checkpoint kept every 100k; paper: the paper's run (for a GPU)")
    tr.add_argument("--out", required=True)
    tr.add_argument("--steps", type=_int_range(1, 10**10), default=None, help="override the preset's total steps")
    tr.add_argument("--seed", type=SEED, default=None)
    tr.add_argument("--resume", action="store_true", help="continue from OUT/checkpoints/latest.pt")
    tr.add_argument("--overwrite", action="store_true", help="delete the run already in OUT and train afresh")
    tr.add_argument("--weights", default=None, help="aesthetic model (default: the shipped model)")
    tr.add_argument("--bank-cache", default=BANK_CACHE)
    tr.add_argument("--device", default="auto")
    tr.add_argument("--features", choices=["multi", "last"], default=None, help="last: the w/o multi-layer ablation")
    tr.add_argument("--n-actions", type=int, choices=[9, 5], default=None, help="5: the w/o 10/90 rotations ablation")
    tr.add_argument("--no-lstm", action="store_true", help="ablation: MLP policy")
    tr.add_argument("--no-score-diff", action="store_true", help="ablation: no score-difference reward")
    tr.add_argument("--no-exploration", action="store_true", help="ablation: no exploration bonus")
    tr.add_argument("--init-from", metavar="CHECKPOINT",
                    help="fine-tune: start from another run's training checkpoint (its checkpoints/latest.pt, "
                         "step_N.pt or final.pt): its weights, optimiser and zeta; this run's steps count from 0")
    tr.add_argument("--env-workers", type=_int_range(1, 1024), default=None, metavar="W",
                    help="split the preset's environments over W worker processes, each rendering and scoring its "
                         "share (the learner stays in this process); a divisor of the environments; default 1: all "
                         "in this process")
    tr.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                    help="the env workers as Ray actors (pip install 'autophoto[ray]'): without ADDRESS on a Ray "
                         "instance started here with this machine's cores (ports on 127.0.0.1, stopped at the end); "
                         "with one (auto, HOST:PORT, ray://HOST:PORT) on that running cluster")
    tr.add_argument("--worker-cpus", type=_int_range(1, 1024), default=None, metavar="N",
                    help="threads of each env worker, the CPUs each Ray actor declares (default: the cores / W)")
    tr.add_argument("--worker-gpus", type=_float_range(0, 64), default=0.0, metavar="G",
                    help="GPUs each Ray actor declares; its aesthetic model runs there (with --ray; default 0)")
    _add_settings(tr, "--set reward.time_penalty=0")
    tr.set_defaults(fn=cmd_train, outputs=(("--out", "dir"), ("--bank-cache", "dir")))


def _add_agent(sub) -> None:
    """``autophoto agent``: agent files to and from SB3 zips."""
    ag = sub.add_parser("agent", help="agent files: export to / import from SB3 zips").add_subparsers(
        dest="sub", required=True)
    ax = ag.add_parser("export", help="write an agent as an SB3 zip that RecurrentPPO.load opens")
    ax.add_argument("--agent", default=None, help="agent file (default: the shipped agent)")
    ax.add_argument("--out", required=True, help="the .zip to write")
    ax.set_defaults(fn=cmd_agent_export, outputs=(("--out", "file"),))
    ai = ag.add_parser("import", help="an SB3 zip's policy (read through its policy.pth tensors only) as an agent file")
    ai.add_argument("--zip", required=True)
    ai.add_argument("--out", required=True, help="the .pt agent file to write")
    ai.add_argument("--scorer-hash", default=None, help="the aesthetic model whose features it was trained on")
    ai.set_defaults(fn=cmd_agent_import, outputs=(("--out", "file"),))


def _add_imitation(sub) -> None:
    """``autophoto imitation``: the imitation baseline."""
    im = sub.add_parser("imitation", help="the Imitation Learning baseline").add_subparsers(dest="sub", required=True)
    it = im.add_parser("train", help="Greedy demonstrations that beat tau, then behaviour cloning (resumable)")
    it.add_argument("--preset", choices=["cpu", "paper"], default="cpu")
    it.add_argument("--out", required=True)
    it.add_argument("--demos", type=_int_range(1, 10**7), default=None, help="override the preset's number of demonstrations")
    it.add_argument("--epochs", type=_int_range(1, 10**5), default=None)
    it.add_argument("--weights", default=None, help="aesthetic model (default: the shipped model)")
    it.add_argument("--bank-cache", default=BANK_CACHE)
    _add_settings(it, "--set tau_rule=radius")
    it.set_defaults(fn=cmd_imitation_train, outputs=(("--out", "dir"), ("--bank-cache", "dir")))


def _eval_common(p, episodes: int) -> None:
    """The options evaluate and study share."""
    from .evaluation.protocol import (
        MAX_START_STATES,  # not at module level: protocol pulls in numpy and the agents
    )

    p.add_argument("--split", action="append", type=_split, default=None,
                   help="scene split (repeatable; default apartments/test); or --family/--seeds")
    p.add_argument("--family", type=_family, default=None)
    p.add_argument("--seeds", type=_seeds, default=None, help="e.g. 1000-1004")
    p.add_argument("--episodes-per-scene", type=_int_range(1, MAX_START_STATES), default=episodes)
    p.add_argument("--seed", type=SEED, default=0, help="seed of the start states")
    p.add_argument("--budget-limit", type=_int_range(0, MAX_EPISODE_ACTIONS), default=16, help="baselines' budget (paper: 16)")
    p.add_argument("--agent", default=None, help="PPO agent file (.pt; an SB3 zip is read through its policy.pth only; default: the shipped agent)")
    p.add_argument("--imitation", default=None, help="imitation policy (default: the shipped one)")
    p.add_argument("--deterministic", action="store_true", help="learned agents act greedily (default: sample)")
    p.add_argument("--bank-cache", default=BANK_CACHE)
    p.add_argument("--weights", default=None,
                   help="aesthetic model every method scores with (default: the shipped one; a learned agent "
                        "trained on another is refused)")
    p.add_argument("--n-envs", type=N_ENVS, default=8)
    p.add_argument("--checkpoint", default=None, help="resumable partial results (PATH.<rule>.json)")
    p.add_argument("--json", default=None)
    p.add_argument("--into-package", action="store_true",
                   help="let the recording flag write into a card shipped inside the package")
    p.add_argument("--record-nonstandard", action="store_true",
                   help="record a protocol other than the card's (both test splits, its episodes and seed)")
    _add_settings(p, "--set features=last")


def _add_evaluation(sub) -> None:
    """``autophoto evaluate`` (Table II) and ``autophoto study``."""
    ev2 = sub.add_parser("evaluate", help="Table II: every method from the same seeded starts")
    ev2.add_argument("--methods", default="autophoto,random,rule-of-thirds,greedy,keyframe,imitation")
    ev2.add_argument("--budget", choices=["moves", "actions", "both"], default="both",
                     help="baselines' budget rule: 16 effective moves (probes free) or 16 actions in all")
    ev2.add_argument("--figures", default=None, help="folder for the Table II bar chart and episode lengths")
    ev2.add_argument("--record-cards", action="store_true",
                     help="write each learned method's Table II into the card beside its artifact (the card's "
                          "standard protocol only, never a shipped card: see --record-nonstandard, --into-package)")
    _eval_common(ev2, 100)
    ev2.set_defaults(fn=cmd_evaluate, outputs=EVAL_OUTPUTS + (("--figures", "dir"),))
    st = sub.add_parser("study", help="simulated preference study: initial view vs captured photo")
    st.add_argument("--method", default="autophoto")
    st.add_argument("--results", default=None, help="an evaluate --json file to take the episodes from")
    st.add_argument("--photos", type=_int_range(1, 100_000), default=64, help="pairs shown (paper: 64 photos)")
    st.add_argument("--participants", type=_int_range(1, 100_000), default=46)
    st.add_argument("--record-card", action="store_true", help="write the result into the method's artifact card")
    _eval_common(st, 4)
    st.set_defaults(fn=cmd_study, outputs=EVAL_OUTPUTS, study_command=None)
    _add_study_web(st)


def _web_study_inputs(p) -> None:
    """What a study database is made from (serve and simulate): checked against a database that exists."""
    from .evaluation.studyweb.store import MAX_PHOTO_SIZE, MAX_PHOTOS, MIN_PHOTO_SIZE

    p.add_argument("--db", required=True, help="the study's SQLite database (made here from --results when it "
                                               "does not exist; its photographs go to DB-STEM.images/ beside it)")
    p.add_argument("--results", default=None, help="an `autophoto evaluate --json` file (needed to make the database; "
                                                   "an existing one must have been made from this file)")
    p.add_argument("--methods", default=None, help="comma-separated methods whose episodes are shown "
                                                   "(default autophoto; several: one pair set each)")
    p.add_argument("--photos", type=_int_range(1, MAX_PHOTOS), default=None,
                   help="pairs per method, chosen as `autophoto study` chooses them (default 64, the paper's)")
    p.add_argument("--photo-size", type=_int_range(MIN_PHOTO_SIZE, MAX_PHOTO_SIZE), default=None,
                   help="side of the photographs in pixels, rendered once (default 512)")
    p.add_argument("--seed", type=SEED, default=None, help="seed of the pair choice and the participants (default 0)")


STUDY_SERVE_EPILOG = """\
several participants on one machine (a lab):
  Start the server once; it prints the study's address and a "new participant" link
  (http://127.0.0.1:PORT/new). Each person reads the consent page, answers every pair and
  ends on a page with their completion code; their last answer ends their session in
  that browser, so the next person to open the study's address starts as a new
  participant. Before seating someone at a browser where the previous person did not
  finish (or to be sure), open the /new link: it ends that browser's session and shows
  the consent page. A person who stops half-way can go on later from the address of
  their own study page (/s/...), which the page shows; a browser keeps an unfinished
  session for 4 hours. One server serves several browsers (or browser profiles) at
  once. `autophoto study analyze --codes` lists the completion codes and `--code CODE`
  finds the participant of one.

the server answers only requests for the address it serves (127.0.0.1, localhost or
[::1] with its port, or --host) and from its own pages; the database is readable by
its owner only and the request log shows no session token."""


def _add_study_web(st) -> None:
    """``autophoto study serve | simulate | analyze``: the study with people, in a browser."""
    st.epilog = ("the preference study with people: `autophoto study serve --results T2.json --db study.sqlite` "
                 "(a local web page), `autophoto study simulate --db study.sqlite --participants N` (simulated "
                 "participants through the same HTTP endpoints), `autophoto study analyze --db study.sqlite`; "
                 "see `autophoto study serve --help`")
    words = st.add_subparsers(dest="study_command", required=False, metavar="{serve,simulate,analyze}",
                              title="the study with people (put the word right after `study`)")
    sv = words.add_parser("serve", help="serve the study as a local web page; judgements go to a SQLite database",
                          formatter_class=argparse.RawDescriptionHelpFormatter, epilog=STUDY_SERVE_EPILOG)
    _web_study_inputs(sv)
    sv.add_argument("--port", type=_int_range(0, 65535), default=8765, help="TCP port (0: a free one)")
    sv.add_argument("--host", default="127.0.0.1",
                    help="address to listen on (default 127.0.0.1, this machine only; a LAN address or 0.0.0.0 "
                         "opens the study to the network, with a warning)")
    sv.add_argument("--quiet", action="store_true", help="no request log")
    sv.add_argument("--parent-pid", type=_int_range(1), default=None, help=argparse.SUPPRESS)
    sv.set_defaults(fn=cmd_study_serve, outputs=(("--db", "file"),))
    sm = words.add_parser("simulate", help="simulated panel participants take the study through its HTTP endpoints")
    _web_study_inputs(sm)
    sm.add_argument("--participants", type=_int_range(1, 10_000), default=46,
                    help="simulated participants to add (default 46, as `autophoto study`)")
    sm.add_argument("--careless-rate", type=_float_range(0.0, 1.0), default=0.4,
                    help="share of careless participants (default 0.4, as `autophoto study`)")
    sm.add_argument("--concurrency", type=_int_range(1, 64), default=4, help="participants at a time (default 4)")
    sm.set_defaults(fn=cmd_study_simulate, outputs=(("--db", "file"),))
    an = words.add_parser("analyze", help="the study's statistics from its database (those of `autophoto study`)")
    an.add_argument("--db", required=True, help="the study's SQLite database")
    an.add_argument("--json", default=None, help="write the result (statistics, participants) as JSON here")
    an.add_argument("--csv", default=None, help="write every judgement as CSV here")
    an.add_argument("--min-median-s", type=_float_range(0.0, 3600.0), default=1.0,
                    help="drop a person whose median response time is under this (default 1, the paper's; "
                         "simulated participants are exempt)")
    an.add_argument("--include-partial", action="store_true", help="count participants who have not finished")
    an.add_argument("--codes", action="store_true",
                    help="list the completion codes of the participants who finished (participant, when, kept or "
                         "dropped) instead of the statistics")
    an.add_argument("--code", default=None, metavar="CODE",
                    help="the participant who finished with this completion code (case and dashes ignored)")
    an.set_defaults(fn=cmd_study_analyze, outputs=(("--json", "file"), ("--csv", "file")))


def cmd_ablate(args) -> int:
    from .agents import ppo
    from .evaluation.ablate import ABLATION_STEPS, AblationConfig, ablate, table3_markdown

    # the grid's agent: the preset at the grid's budget and seed, --set KEY=VALUE in its env
    agent = ppo.preset(args.preset, env=_settings(args), total_steps=args.steps or ABLATION_STEPS, seed=args.seed)
    cfg = AblationConfig(agent=agent, spread_seed=None if args.no_spread else args.seed + 1, weights=args.weights,
                         splits=tuple(args.split or ("apartments/test", "lofts/test")),
                         episodes_per_scene=args.episodes_per_scene)
    t3 = ablate(cfg, args.out, only=args.only, resume=args.resume, overwrite=args.overwrite,
                bank_cache=args.bank_cache, device=args.device, workers=args.workers)
    print(table3_markdown(t3))
    print(f"table III: {(Path(args.out) / 'table3.json').resolve()} ({len(t3['variants'])} of {len(cfg.variants)} "
          "variants evaluated)")
    return 0


def _add_ablate(sub) -> None:
    """``autophoto ablate``: Table III."""
    from .evaluation.ablate import ABLATION_STEPS, VARIANTS
    from .evaluation.protocol import MAX_START_STATES

    ab = sub.add_parser("ablate", help="Table III: train and evaluate the ablation variants (resumable grid)")
    ab.add_argument("--preset", choices=["cpu", "paper"], default="cpu")
    ab.add_argument("--out", required=True, help="the grid's folder: a run per variant and seed, eval/, table3.*")
    ab.add_argument("--only", nargs="+", choices=list(VARIANTS), default=None, metavar="VARIANT",
                    help=f"run these variants only ({', '.join(VARIANTS)})")
    ab.add_argument("--steps", type=_int_range(1, 100_000_000), default=None,
                    help=f"training steps of every variant (default {ABLATION_STEPS:,})")
    ab.add_argument("--seed", type=SEED, default=0, help="training seed (the second seed of full and no-lstm: +1)")
    ab.add_argument("--no-spread", action="store_true", help="no second training seed")
    ab.add_argument("--weights", default=None, help="aesthetic model (default: the shipped model)")
    ab.add_argument("--split", action="append", type=_split, default=None,
                    help="evaluation splits (default: apartments/test and lofts/test)")
    ab.add_argument("--episodes-per-scene", type=_int_range(1, MAX_START_STATES), default=20)
    ab.add_argument("--resume", action="store_true", help="continue the grid in --out (the same configuration)")
    ab.add_argument("--overwrite", action="store_true", help="delete the grid in --out and start again")
    ab.add_argument("--bank-cache", default=BANK_CACHE)
    ab.add_argument("--device", default="cpu")
    ab.add_argument("--workers", type=_int_range(1, 64), default=1,
                    help="points run at once, a process each, the cores shared out (2 on a 2-core CPU: 1.6x the "
                         "steps a second, `autophoto bench train`)")
    _add_settings(ab, "--set tau_k=50")
    ab.set_defaults(fn=cmd_ablate, outputs=(("--out", "dir"), ("--bank-cache", "dir")))


def cmd_reproduce(args) -> int:
    from . import reproduce as R

    if args.plan:
        print(R.format_plan(R.plan(args.root, only=args.only), args.root))
        return 0
    R.check_root(Path(args.root))  # a folder of the user's is refused first
    if os.environ.get("AUTOPHOTO_QUICK") == "1":
        raise InputError("AUTOPHOTO_QUICK=1 shrinks every recipe, and the chain makes the full-size results (its "
                         "stages check the recipes' configurations): unset it, or use --plan")
    _check_out(args.root, "--root", "dir")
    return R.run(args.root, only=args.only)


def _add_reproduce(sub) -> None:
    """``autophoto reproduce``: the whole chain from nothing (``make reproduce``)."""
    from .reproduce import DEFAULT_ROOT, STAGES

    rp = sub.add_parser("reproduce", help="the whole chain from nothing (data, models, agent, Tables I-III, study) "
                                          "into one folder, resumable: skips what is done, resumes what is partial")
    rp.add_argument("--plan", action="store_true",
                    help="only print the stages, what exists already under --root, their durations on our CPU and "
                         "the total")
    rp.add_argument("--root", default=DEFAULT_ROOT, help=f"the output folder of every stage (default {DEFAULT_ROOT})")
    rp.add_argument("--only", nargs="+", choices=[s.name for s in STAGES], default=None, metavar="STAGE",
                    help=f"run (or plan) these stages only ({', '.join(s.name for s in STAGES)})")
    rp.set_defaults(fn=cmd_reproduce)


def cmd_breakdown(args) -> int:
    from .evaluation import breakdown as B
    from .evaluation.protocol import canonical_method
    from .evaluation.results import read_results

    methods = [canonical_method(m.strip()) for m in args.methods.split(",") if m.strip()] if args.methods else None
    res = read_results(args.results, methods)
    if args.behaviour:
        rows = B.behaviour(res, by=args.by, methods=methods)
        print(B.behaviour_markdown(rows, by=args.by))
    else:
        rows = B.breakdown(res, by=args.by, methods=methods)
        print(B.breakdown_markdown(rows, by=args.by))
    if args.json:
        from .runs import write_text

        write_text(Path(args.json), json.dumps({"by": args.by, "results": str(args.results), "rows": rows},
                                               indent=1))
        print(f"breakdown: {Path(args.json).resolve()}")


def _add_breakdown(sub) -> None:
    """``autophoto breakdown``: Table II per family, mood, palette... of a results file."""
    from .evaluation.breakdown import LOOK_KEYS

    bd = sub.add_parser("breakdown", help="Table II of an evaluate --json file per family, lighting mood, palette...")
    bd.add_argument("--results", required=True, help="an `autophoto evaluate --json` file")
    bd.add_argument("--by", default="family,mood",
                    help=f"comma-separated keys to group by: {', '.join(LOOK_KEYS + ('scene',))} (default family,mood)")
    bd.add_argument("--methods", default=None, help="comma-separated methods (default: every method in the file)")
    bd.add_argument("--behaviour", action="store_true",
                    help="how the episodes went instead: distance from the start, captures from the start spot, "
                         "room changes, unchanged headings, share of turns")
    bd.add_argument("--json", default=None, help="write the rows as JSON here")
    bd.set_defaults(fn=cmd_breakdown, outputs=(("--json", "file"),))


def cmd_compare(args) -> int:
    from .evaluation.paired import compare, compare_markdown
    from .evaluation.protocol import canonical_method
    from .evaluation.results import read_results

    seen: dict = {}
    for f in args.results:  # the same file twice compares a run with itself
        key = Path(f).resolve()
        if key in seen:
            raise InputError(f"{f} is given twice (also as {seen[key]}): compare pairs different runs of one protocol, "
                             "the first the base; give each results file once")
        seen[key] = f
    names = [n.strip() for n in args.names.split(",")] if args.names else [Path(f).stem for f in args.results]
    if len(names) != len(args.results) or len(set(names)) != len(names):
        raise InputError(f"--names gives {len(names)} distinct name(s) for {len(args.results)} results file(s); give "
                         "one name a file, comma-separated and all different")
    method = canonical_method(args.method)
    runs = {n: read_results(f, [method]) for n, f in zip(names, args.results)}
    rows = compare(runs, method=method)
    print(compare_markdown(rows))
    if args.json:
        from .runs import write_text

        write_text(Path(args.json), json.dumps({"method": args.method, "results": dict(zip(names, args.results)),
                                                "rows": rows}, indent=1))
        print(f"comparison: {Path(args.json).resolve()}")
    return 0


def _add_compare(sub) -> None:
    """``autophoto compare``: runs evaluated from the same starts, paired episode by episode."""
    cm = sub.add_parser("compare", help="paired comparison of evaluate --json files from the same starts (which "
                                        "lever matters)")
    cm.add_argument("results", nargs="+", help="`autophoto evaluate --json` files of the same protocol; the first "
                                               "is the base")
    cm.add_argument("--names", default=None, help="comma-separated row names (default: the files' stems)")
    cm.add_argument("--method", default="autophoto", help="the method compared (default autophoto)")
    cm.add_argument("--json", default=None, help="write the rows as JSON here")
    cm.set_defaults(fn=cmd_compare, outputs=(("--json", "file"),))


def _add_capture(sub) -> None:
    """``autophoto capture``: the main job."""
    from .evaluation.protocol import (
        MAX_START_STATES,  # not at module level: protocol pulls in numpy and the agents
    )

    cp = sub.add_parser("capture", aliases=["demo"],
                        help="the main job: the agent photographs a scene; pictures and a replay")
    cp.add_argument("--family", type=_family, default=DEMO_FAMILY)
    cp.add_argument("--seed", type=SEED, default=DEMO_SEED)
    cp.add_argument("--out", default="out/capture")
    cp.add_argument("--start", type=_int_range(0, MAX_START_STATES - 1), default=DEMO_START,
                    help="index into the scene's seeded start states (the default scene and start: the demo's, the "
                         "shipped agent's usual episode in an unseen loft)")
    cp.add_argument("--start-seed", type=SEED, default=0, help="seed of the start states (as in evaluate)")
    cp.add_argument("--pose", default=None, help="explicit start pose x,y,yaw instead of --start")
    cp.add_argument("--method", default="autophoto", help="autophoto or imitation")
    cp.add_argument("--agent", default=None)
    cp.add_argument("--imitation", default=None)
    cp.add_argument("--deterministic", action="store_true")
    cp.add_argument("--bank-cache", default=BANK_CACHE)
    cp.add_argument("--photo-size", type=IMAGE_SIDE, default=512)
    cp.add_argument("--no-html", action="store_true")
    cp.add_argument("--no-video", action="store_true", help="no episode video (episode.mp4 or episode.gif)")
    _add_settings(cp, "--set max_actions=50")
    cp.set_defaults(fn=cmd_capture, outputs=(("--out", "dir"), ("--bank-cache", "dir")))


def _add_tour(sub) -> None:
    """``autophoto tour``: a random tour of a scene."""
    d = sub.add_parser("tour", help="a scene's random tour: filmstrip, map, gallery and a meshcat HTML")
    d.add_argument("--out", default="out/tour")
    d.add_argument("--family", type=_family, default="apartments")
    d.add_argument("--seed", type=SEED, default=3)
    d.add_argument("--steps", type=_int_range(1, MAX_WALK_STEPS), default=23)
    d.set_defaults(fn=cmd_tour, outputs=(("--out", "dir"),))


def build_parser() -> argparse.ArgumentParser:
    """The `autophoto` parser: one small function per command group."""
    ap = argparse.ArgumentParser(prog="autophoto", description="AutoPhoto: aesthetic photo capture in MuJoCo homes")
    sub = ap.add_subparsers(dest="command", required=True)
    for add in (_add_scenes, _add_bench, _add_aesthetics, _add_data, _add_bank, _add_train, _add_agent, _add_imitation, _add_evaluation, _add_breakdown, _add_compare, _add_ablate, _add_capture, _add_tour, _add_reproduce):
        add(sub)
    return ap


_SIGINT_SEEN: list[bool] = []


def _note_sigint(signum, frame):
    """Python's own SIGINT behaviour (raise KeyboardInterrupt), remembering that it happened: a
    Ctrl-C that lands inside a C extension's import (``import mujoco`` at the first render) comes
    back as an ImportError, which would otherwise be reported as a broken OpenGL install."""
    _SIGINT_SEEN.append(True)
    signal.default_int_handler(signum, frame)


def _interrupted() -> int:
    # a second Ctrl-C (or one still pending) while the process winds down must not turn the
    # exit into a death by SIGINT: we have answered the first one
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    print("\nautophoto: interrupted", file=sys.stderr)
    return 130


def internal_error_line() -> str:
    """The line printed under the traceback of an error that is not an :class:`AutoPhotoError`."""
    from . import __version__

    return (f"autophoto: internal error (a bug in autophoto {__version__}): please report it with the command "
            "and the traceback above")


def main(argv=None) -> int:
    """The ``autophoto`` command: 0 when it succeeds; 2 and one ``autophoto: error: ...`` line for
    a usage error or any :class:`~autophoto.errors.AutoPhotoError` (an error the user can fix) or an
    error of the OS; 130 on Ctrl-C; 1, the traceback and :func:`internal_error_line` for anything
    else (a bug)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(_join_pose(argv))
    args.argv = argv  # what cards record as the command
    _SIGINT_SEEN.clear()
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not where SIGINT is ignored
        signal.signal(signal.SIGINT, _note_sigint)
    try:
        _check_outputs(args)  # an unwritable path fails now, not after the work
        return int(args.fn(args) or 0)
    except AutoPhotoError as e:  # what the user can fix: one line, no traceback
        if _SIGINT_SEEN:  # the error is the interrupt, seen through an extension module
            return _interrupted()
        print(f"autophoto: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # from the OS (a disk full, a permission denied, a path that changed): one line
        if _SIGINT_SEEN:
            return _interrupted()
        where = f"{e.filename}: " if e.filename else ""
        print(f"autophoto: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: the command saved what it saves on interrupt; no traceback
        return _interrupted()
    except Exception:  # anything else is a bug of autophoto: its traceback, and how to report it
        if _SIGINT_SEEN:
            return _interrupted()
        import traceback

        traceback.print_exc()
        print(internal_error_line(), file=sys.stderr)
        return 1
    finally:
        if signal.getsignal(signal.SIGINT) is _note_sigint:
            signal.signal(signal.SIGINT, signal.default_int_handler)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
