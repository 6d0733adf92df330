"""Ship the ablations' results (no weights) as the notebooks and the README read them:

    python tools/ship_ablations.py table3 runs/ablate --command "autophoto ablate ..."
    python tools/ship_ablations.py loss runs/loss-ablation --command "autophoto aesthetics ablate-loss ..."

``table3`` gathers the grid's finished points (``autophoto.evaluation.ablate.table3``) into
``autophoto/weights/table3-w<W>.gz`` and its card ``table3-w<W>.json``, and ships the agents of
``--agents`` (default ``ablate.SHIPPED_AGENT_VARIANTS``, the grid's main seed) as
``ablate-w<W>-<variant>.pt`` with a card each, their Table III rows as metrics; ``loss`` ships the grid's
``loss_ablation.json`` as ``loss-ablation-w<W>.gz`` and its card. A grid with points or variants
missing is refused unless ``--partial`` (the card then names what is missing).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _shippable(where, what, missing, command, partial, dest) -> Path:
    """``dest``, where a grid with ``missing`` parts may be shipped; else exit naming why."""
    if missing and not partial:
        raise SystemExit(f"{where}: {what} not finished: {', '.join(missing)} (finish them with `{command} ... "
                         "--resume`, or ship what is there with --partial)")
    return Path(dest)


def _figure(draw, path) -> None:
    """Draw the README's figure of the shipped results into ``path`` (written atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    from autophoto.viz.figures import save_figure

    print(f"{save_figure(draw(), path)}")


def _table3(a) -> int:
    from autophoto.cards import ship_results
    from autophoto.evaluation import ablate as A
    from autophoto.runs import plain
    from autophoto.versions import versions

    grid = Path(a.grid)
    cfg = A.AblationConfig.from_json(json.loads((grid / "ablate.json").read_text()))
    t3 = A.table3(cfg, grid)
    missing = [A.point_name(v, s) for v, s in cfg.points()
               if str(s) not in t3["variants"].get(v, {}).get("seeds", {})]
    dest = _shippable(grid, "points", missing, "autophoto ablate", a.partial, A.SHIPPED_TABLE3)
    metrics = {v: {f: {k: s[k] for k in ("n", "success_rate", "success_se", "median_steps", "forced_capture_rate",
                                         "mean_distance_m", "success_scene_rate", "success_scene_se") if k in s}
                   for f, s in row["families"].items()} for v, row in t3["variants"].items()}
    card = {"what": "Table III (Sec. 7.5) of the shipped chain: every ablation variant trained by the same "
                    "recipe and evaluated from the same starts (summaries and learning curves, no weights); "
                    "autophoto.evaluation.ablate.load_shipped_table3 reads it after checking this card",
            "command": a.command, "config": plain(cfg.to_json()),
            "seed": {"train": cfg.agent.seed, "spread": cfg.spread_seed, "eval": cfg.eval_seed},
            "data": {"grid": str(grid), "points": [A.point_name(v, s) for v, s in cfg.points()],
                     "missing": missing},
            "metrics": {"table3": metrics, "markdown": A.table3_markdown(t3)},
            "versions": versions(), "notes": a.notes}
    # default: those of SHIPPED_AGENT_VARIANTS that are finished (a missing one was refused above unless --partial)
    agents = [v for v in A.SHIPPED_AGENT_VARIANTS if v in t3["variants"]] if a.agents is None else list(a.agents)
    unknown = [v for v in agents if v not in t3["variants"]]
    if unknown:
        raise SystemExit(f"--agents {', '.join(unknown)}: not finished in {grid}; finished: "
                         f"{', '.join(t3['variants']) or 'none'}")
    ship_results(json.dumps(t3, indent=1, allow_nan=False), dest, card, "table3")
    for v in agents:
        _ship_agent(a, cfg, grid, v, t3["variants"][v])
    if a.figure:  # the README's figures: the bars, and beside them the move mix (<figure>_moves.png) and
        # headings seen against success (<figure>_headings.png), where the rows record them
        from autophoto.viz.evaluation import headings_vs_success, move_mix_bars, table3_bars

        _figure(lambda: table3_bars(t3), a.figure)
        fams = [f for row in t3["variants"].values() for s in row["seeds"].values() for f in s["families"].values()]
        fig = Path(a.figure)
        if any("moves" in f for f in fams):
            _figure(lambda: move_mix_bars(t3), fig.with_name(f"{fig.stem}_moves{fig.suffix}"))
        if any(f.get("mean_headings") is not None for f in fams):
            _figure(lambda: headings_vs_success(t3), fig.with_name(f"{fig.stem}_headings{fig.suffix}"))
    print(A.table3_markdown(t3))
    print(f"{dest} ({dest.stat().st_size / 1e3:.0f} kB) and its card {dest.with_suffix('.json').name}")
    return 0


def _ship_agent(a, cfg, grid, variant, row) -> None:
    """Ship the agent of ``variant``'s main-seed point beside the table, its Table III row as metrics."""
    from autophoto.agents import ppo
    from autophoto.evaluation import ablate as A
    from autophoto.paths import shipped

    point = A.point_name(variant, cfg.agent.seed)
    dest = A.shipped_agent_path(variant)
    aes = cfg.weights or f"autophoto/weights/{shipped('aesthetic').name}"
    metrics = {"table3": {"point": point, "families": row["seeds"][str(cfg.agent.seed)]["families"],
                          "splits": list(cfg.splits), "episodes_per_scene": cfg.episodes_per_scene,
                          "eval_seed": cfg.eval_seed}}
    notes = (f"Table III point {point} ({A.VARIANTS[variant].label}: without {A.VARIANTS[variant].removes}); "
             f"trained by the grid's command with the ablation budget of {cfg.agent.total_steps:,} steps, chosen from the "
             "shipped agent's learning curve on training homes. " + (a.notes or "")).strip()
    ppo.ship(grid / point, dest=dest, metrics=metrics, command=f"{a.command} --only {variant}", notes=notes,
             aesthetic_model=aes, choices_made_on="training homes (the budget: the shipped agent's learning curve)")
    print(f"{dest} ({dest.stat().st_size / 1e6:.1f} MB) and its card {dest.with_suffix('.json').name}")


def _loss(a) -> int:
    from autophoto.aesthetics import loss_ablation as L
    from autophoto.cards import ship_results
    from autophoto.versions import versions

    path = Path(a.grid)
    path = path / "loss_ablation.json" if path.is_dir() else path
    res = L.load_loss_ablation(path)
    if res is None:
        raise SystemExit(f"{path}: no loss-ablation results there")
    if res.get("quick"):
        raise SystemExit(f"{path}: a quick-mode grid (AUTOPHOTO_QUICK=1); ship a real one")
    cfg = res["config"]
    missing = [v for v in cfg["variants"] if v not in res["variants"]]
    dest = _shippable(path, "variants", missing, "autophoto aesthetics ablate-loss", a.partial,
                      L.SHIPPED_LOSS_ABLATION)
    metrics = {v: r["table1"] for v, r in res["variants"].items()}
    card = {"what": "the aesthetic model's loss ablation (Sec. 5 eq. 3, Sec. 6.1) on the training sets: "
                    "each variant trained from scratch at a common budget, Table I on val, test and lofts (results "
                    "only, no weights); autophoto.aesthetics.loss_ablation.load_loss_ablation reads it after "
                    "checking this card",
            "command": a.command or res.get("command", ""), "config": cfg, "seed": cfg["seed"],
            "data": {**res["data"], "results": str(path), "missing": missing},
            "metrics": {"table1": metrics,
                        "markdown": {sp: L.loss_ablation_markdown(res, sp) for sp in cfg["splits"]},
                        "effects_markdown": L.loss_ablation_effects(res) if "rank" in res["variants"] else ""},
            "versions": versions(), "notes": a.notes}
    ship_results(json.dumps(res, indent=1, allow_nan=False), dest, card, "loss-ablation")
    if a.figure:
        from autophoto.viz.aesthetics import loss_ablation_bars

        _figure(lambda: loss_ablation_bars(res), a.figure)
    for sp in cfg["splits"]:
        print(f"## {sp}\n{L.loss_ablation_markdown(res, sp)}\n")
    print(card["metrics"]["effects_markdown"])
    print(f"{dest} ({dest.stat().st_size / 1e3:.0f} kB) and its card {dest.with_suffix('.json').name}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=("table3", "loss"))
    ap.add_argument("grid", help="the grid's folder (table3: an `autophoto ablate --out` folder; loss: an "
                                 "`ablate-loss --out` folder or its loss_ablation.json)")
    ap.add_argument("--command", required=True, help="the command that made the grid")
    ap.add_argument("--notes", default="")
    ap.add_argument("--partial", action="store_true", help="ship a grid with points missing (named in the card)")
    ap.add_argument("--agents", nargs="*", default=None,
                    help="table3: the variants whose main-seed agents are shipped too (default: "
                         "ablate.SHIPPED_AGENT_VARIANTS; none: --agents with no names)")
    ap.add_argument("--figure", default=None,
                    help="the README's figure of it (default docs/table3.png, with docs/table3_moves.png and "
                         "docs/table3_headings.png beside it, "
                         "or docs/loss_ablation.png; '' for none)")
    a = ap.parse_args(argv)
    if a.figure is None:
        a.figure = str(Path(__file__).resolve().parents[1] / "docs" /
                       ("table3.png" if a.what == "table3" else "loss_ablation.png"))
    return _table3(a) if a.what == "table3" else _loss(a)


if __name__ == "__main__":
    sys.exit(main())
