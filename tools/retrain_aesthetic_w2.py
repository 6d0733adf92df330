"""Issue 13's aesthetic retrain on world 2: the cpu recipe on world-2 apartments/train, with the
iteration budget read off the validation split (apartments/val), never off a test split.

    python tools/retrain_aesthetic_w2.py [--out runs/w2] [--every 1500]

Resumable at every stage (sets are reused when made from the same scenes; training resumes from
its checkpoint; each validation row is written once to OUT/val_curve.json). Steps:
1. every set of the recipe from world 2: train, val, apartments/test and lofts/test;
2. the shipped world-1 model measured on world 2's val (how far the old model falls);
3. the cpu recipe trained in parts of ``--every`` iterations; after each part the checkpoint's
   model is measured on val (Table I metrics), written to OUT/val_curve.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="runs/w2")
    ap.add_argument("--every", type=int, default=1500)
    ap.add_argument("--preset", default="cpu")
    ap.add_argument("--finetune", type=int, default=0, metavar="ITERATIONS",
                    help="instead of the cpu recipe from scratch: fine-tune the shipped world-1 model for this many "
                         "iterations (lr 3e-4, warm-up 50, the recipe's cosine decay) into OUT/ft")
    ap.add_argument("--ven", action="store_true",
                    help="with --finetune: fine-tune the shipped world-1 VEN-like model instead (CPC-like crops only, "
                         "ranking loss only) into OUT/ft-ven; --ship then ships it beside aesthetic-cpu-w2")
    ap.add_argument("--ship", action="store_true",
                    help="once trained: Table I on val, apartments/test and lofts/test, and ship aesthetic-cpu-w2")
    a = ap.parse_args(argv)

    from autophoto._io import atomic_write
    from autophoto.aesthetics.evaluate import load_heldout, model_score_fn, table1
    from autophoto.aesthetics.model import make_model
    from autophoto.aesthetics.recipe import SET_NAMES, ensure_sets, recipe, train_recipe
    from autophoto.aesthetics.train import load_train_checkpoint
    from autophoto.paths import WEIGHTS_DIR

    out = Path(a.out)
    data = out / "data"
    ensure_sets(data, a.preset, SET_NAMES, quick=False, world=2)
    curve_path = out / "val_curve.json"
    curve = json.loads(curve_path.read_text()) if curve_path.exists() else {}
    held = load_heldout(data / "ava-val", data / "cpc-val")

    def record(key, fn):
        if key in curve:
            return
        curve[key] = table1(fn, held, seed=0)
        text = json.dumps(curve, indent=1, sort_keys=True).encode()
        atomic_write(curve_path, lambda f: f.write(text))
        print(key, {k: round(v, 4) for k, v in curve[key].items() if isinstance(v, float)}, flush=True)

    record("world1-shipped", model_score_fn(WEIGHTS_DIR / f"aesthetic-{a.preset}.pt"))
    if a.finetune and a.ven:
        return finetune_ven(a, out, data, curve, record)
    if a.finetune:
        return finetune(a, out, data, curve, record)
    total = recipe(a.preset, quick=False)["train"].iterations
    ck = out / "aes" / "ours" / "checkpoint.pt"
    done = int(load_train_checkpoint(ck)["iteration"]) if ck.exists() else 0
    while done < total:
        r = train_recipe(a.preset, out / "aes", data_root=data, modes=("full",), world=2, resume=ck.exists(),
                         stop_after=a.every - done % a.every, quick=False)
        done = r["full"].iterations
        model = make_model(a.preset)
        model.load_state_dict(load_train_checkpoint(ck)["model"])
        model.eval()
        record(f"iter{done}", model_score_fn(model))
    if a.ship:
        from autophoto.aesthetics.recipe import ship

        rows = {k: {m: round(v[m], 4) for m in ("furnished_spearman", "furnished_small_margin_acc", "exposure",
                                                 "ava_cross_view", "cpc_crop_ranking")} for k, v in curve.items()}
        note = ("Trained by the cpu recipe (4500 iterations, the same data sizes, seeds, loss and schedule as "
                "aesthetic-cpu.pt) on sets from world 2's apartments/train scenes, by "
                "tools/retrain_aesthetic_w2.py, in parts of " + str(a.every) + " iterations; after each part the "
                "checkpoint was measured on apartments/val (never a test split). Validation curve (and the world-1 "
                "model on the same val sets): " + json.dumps(rows, sort_keys=True) + ". train_wall_s was measured "
                "on a 2-core CPU shared with other jobs for part of the run.")
        res = ship(out / "aes", data_root=data, preset=a.preset, ven=False, world=2, name=f"aesthetic-{a.preset}-w2",
                   splits=("val", "test", "lofts"), notes={"ours": note})
        print(json.dumps({k: {m: round(v, 4) for m, v in r.items() if isinstance(v, float)} for k, r in res.items()},
                         indent=1))
    return 0


def finetune(a, out, data, curve, record) -> int:
    """The shipped world-1 model fine-tuned on world-2 sets, in parts of ``--every`` iterations,
    each part's checkpoint measured on apartments/val; then (``--ship``) shipped."""
    import dataclasses

    from autophoto.aesthetics.data import AVADataset, CPCDataset
    from autophoto.aesthetics.evaluate import model_score_fn
    from autophoto.aesthetics.model import make_model
    from autophoto.aesthetics.recipe import recipe, ship
    from autophoto.aesthetics.train import load_train_checkpoint, train
    from autophoto.paths import WEIGHTS_DIR

    r = recipe(a.preset, quick=False)
    init = WEIGHTS_DIR / f"aesthetic-{a.preset}.pt"
    cfg = dataclasses.replace(r["train"], iterations=a.finetune, lr=3e-4, warmup=50,
                              init=str(init.relative_to(WEIGHTS_DIR.parents[1])))
    run = out / "ft"
    cpc = CPCDataset(data / "cpc-train", cache_images=10**6)
    ava = AVADataset(data / "ava-train", cache_images=10**6)
    ck = run / "ours" / "checkpoint.pt"
    done = int(load_train_checkpoint(ck)["iteration"]) if ck.exists() else 0
    # what regenerates the weights in one go (a resumed run is the uninterrupted one, bitwise)
    cmd = (f"autophoto aesthetics train --preset {a.preset} --out {run} --world 2 --mode full --data {data} "
           f"--iterations {a.finetune} --lr {cfg.lr} --warmup {cfg.warmup} --init {cfg.init}")
    extra = {"command": cmd,
             "world": 2, "data_sets": {k: str(data / k) for k in ("ava-train", "cpc-train")}, "recipe_data": r["data"]}
    while done < cfg.iterations:
        res = train(cfg, cpc, ava, run / "ours", resume=ck.exists(), stop_after=a.every - done % a.every,
                    card_extra=extra)
        done = res.iterations
        model = make_model(a.preset)
        model.load_state_dict(load_train_checkpoint(ck)["model"])
        model.eval()
        record(f"ft{done}", model_score_fn(model))
    if a.ship:
        keys = ("furnished_spearman", "furnished_small_margin_acc", "exposure", "ava_cross_view", "cpc_crop_ranking")
        rows = {k: {m: round(v[m], 4) for m in keys} for k, v in curve.items()}
        note = (f"The shipped world-1 model (aesthetic-{a.preset}.pt) fine-tuned for {a.finetune} iterations "
                "(lr 3e-4 after 50 warm-up iterations, cosine decay to 2 %, the cpu recipe's batch, losses and data "
                "sizes) on sets from world 2's apartments/train scenes, by tools/retrain_aesthetic_w2.py, in parts of "
                f"{a.every} iterations; after each part the checkpoint was measured on apartments/val (never a test "
                "split). A from-scratch run of the 4500-iteration recipe takes about 112 min on this session's CPU "
                "(1.5 s an iteration) and did not fit. Validation curve (world1-shipped: the starting model on the "
                "same val sets): " + json.dumps(rows, sort_keys=True) + ".")
        res = ship(run, data_root=data, preset=a.preset, ven=False, world=2, name=f"aesthetic-{a.preset}-w2",
                   splits=("val", "test", "lofts"), notes={"ours": note})
        print(json.dumps({k: {m: round(v, 4) for m, v in t.items() if isinstance(v, float)} for k, t in res.items()},
                         indent=1))
    return 0


def finetune_ven(a, out, data, curve, record) -> int:
    """The shipped world-1 VEN-like model fine-tuned on world-2 CPC-like crops exactly as ours was
    (same iterations, learning rate, warm-up and parts, each part measured on apartments/val), so that
    Table I's VEN-like column and the study compare models that saw the same world."""
    import dataclasses

    from autophoto.aesthetics.data import CPCDataset
    from autophoto.aesthetics.evaluate import model_score_fn
    from autophoto.aesthetics.model import make_model
    from autophoto.aesthetics.recipe import recipe, ship
    from autophoto.aesthetics.train import load_train_checkpoint, train
    from autophoto.paths import SHIPPED_AESTHETIC_W2, SHIPPED_VEN

    r = recipe(a.preset, quick=False)
    record("world1-ven-shipped", model_score_fn(SHIPPED_VEN))
    cfg = dataclasses.replace(r["train"], mode="ven", iterations=a.finetune, lr=3e-4, warmup=50,
                              init=str(SHIPPED_VEN.relative_to(SHIPPED_VEN.parents[2])))
    run = out / "ft-ven"
    cpc = CPCDataset(data / "cpc-train", cache_images=10**6)
    ck = run / "ven" / "checkpoint.pt"
    done = int(load_train_checkpoint(ck)["iteration"]) if ck.exists() else 0
    cmd = (f"autophoto aesthetics train --preset {a.preset} --out {run} --world 2 --mode ven --data {data} "
           f"--iterations {a.finetune} --lr {cfg.lr} --warmup {cfg.warmup} --init {cfg.init}")
    extra = {"command": cmd, "world": 2, "data_sets": {"cpc-train": str(data / "cpc-train")},
             "recipe_data": r["data"]}
    while done < cfg.iterations:
        res = train(cfg, cpc, None, run / "ven", resume=ck.exists(), stop_after=a.every - done % a.every,
                    card_extra=extra)
        done = res.iterations
        model = make_model(a.preset)
        model.load_state_dict(load_train_checkpoint(ck)["model"])
        model.eval()
        record(f"ven-ft{done}", model_score_fn(model))
    if a.ship:
        import shutil

        # ship() evaluates ours and VEN-like side by side from one run folder: ours is the shipped
        # world-2 model (copied in, re-measured on the same sets, its card's notes kept)
        (run / "ours").mkdir(parents=True, exist_ok=True)
        shutil.copyfile(SHIPPED_AESTHETIC_W2, run / "ours" / f"aesthetic-{a.preset}.pt")
        shutil.copyfile(SHIPPED_AESTHETIC_W2.with_name(SHIPPED_AESTHETIC_W2.stem + "-train_log.csv"),
                        run / "ours" / "train_log.csv")
        keys = ("cpc_crop_ranking", "exposure", "furnished_spearman", "furnished_small_margin_acc")
        rows = {k: {m: round(v[m], 4) for m in keys} for k, v in curve.items() if "ven" in k}
        note = (f"The shipped world-1 VEN-like model (aesthetic-{a.preset}-ven.pt) fine-tuned for {a.finetune} "
                "iterations in VEN mode (CPC-like crops only, ranking loss only; lr 3e-4 after 50 warm-up "
                "iterations, cosine decay to 2 %) on the CPC-like set of world 2's apartments/train scenes, as "
                "aesthetic-cpu-w2 was fine-tuned from aesthetic-cpu, by `python tools/retrain_aesthetic_w2.py "
                f"--finetune {a.finetune} --ven --every {a.every} --ship`; after each part the checkpoint was "
                "measured on apartments/val. It is not used by the environment or the agents. Validation curve "
                "(world1-ven-shipped: the starting model): " + json.dumps(rows, sort_keys=True) + ".")
        from autophoto.aesthetics.model import load_weights

        ours_note = (load_weights(SHIPPED_AESTHETIC_W2).card or {}).get("notes", "")
        res = ship(run, data_root=data, preset=a.preset, ven=run / "ven" / f"aesthetic-{a.preset}-ven.pt", world=2,
                   name=f"aesthetic-{a.preset}-w2", splits=("val", "test", "lofts"),
                   notes={"ours": ours_note, "VEN-like": note})
        print(json.dumps({k: {m: round(v, 4) for m, v in t.items() if isinstance(v, float)} for k, t in res.items()},
                         indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
