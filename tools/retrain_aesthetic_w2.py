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


if __name__ == "__main__":
    sys.exit(main())
