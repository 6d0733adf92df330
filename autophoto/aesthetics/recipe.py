"""The recipes that make (and re-measure) the shipped aesthetic weights.

    autophoto aesthetics train --preset cpu --out DIR [--resume]
    autophoto aesthetics evaluate --weights W --json out.json

``train`` generates (or reuses) the synthetic training sets from apartments/train scenes,
trains our model and the VEN-like baseline, and writes both weights with their cards.
``evaluate`` generates (or reuses) held-out sets from apartments/test scenes only and
prints Table I for every model given, plus the pixel-statistics baseline.
"""

from __future__ import annotations

import copy
import dataclasses
import os
from pathlib import Path

from ..errors import InputError, MissingFileError
from ..paths import WEIGHTS_DIR
from .train import RECIPES

QUICK = os.environ.get("AUTOPHOTO_QUICK") == "1"

# Held-out sets (never seen in training): "val" (apartments/val, for every recipe choice),
# "test" (apartments/test) and "lofts" (lofts/test, the unseen family), for reporting once.
HELDOUT = {"ava_n": 1500, "cpc_n": 120}
HELDOUT_QUICK = {"ava_n": 160, "cpc_n": 12}
TRAIN_SPLIT, VAL_SPLIT, TEST_SPLIT, LOFTS_SPLIT = "apartments/train", "apartments/val", "apartments/test", "lofts/test"
DATA_SEED, HELDOUT_SEED, VAL_SEED = 0, 1, 2
#: held-out set name -> (split, seed): the sets ``evaluate_weights(split=...)`` measures on
HELDOUT_SPLITS = {"val": (VAL_SPLIT, VAL_SEED), "test": (TEST_SPLIT, HELDOUT_SEED), "lofts": (LOFTS_SPLIT, HELDOUT_SEED)}


def recipe(preset: str, quick: bool = QUICK) -> dict:
    if preset not in RECIPES:
        raise InputError(f"unknown preset {preset!r}; known: {', '.join(RECIPES)}")
    r = copy.deepcopy(RECIPES[preset])
    if quick:  # a smoke-sized run: same code path, tiny budgets
        r["train"] = dataclasses.replace(r["train"], iterations=30, warmup=5, batch_pairs=4)
        r["data"].update(ava_n=120, cpc_n=12)
    return r


SET_NAMES = ("ava-train", "cpc-train", "ava-val", "cpc-val", "ava-test", "cpc-test", "ava-lofts", "cpc-lofts")


def data_paths(root) -> dict[str, Path]:
    root = Path(root)
    return {k: root / k for k in SET_NAMES}


def heldout_names(split: str) -> tuple[str, str]:
    """The (AVA-like, CPC-like) set names of held-out ``split`` ('val', 'test' or 'lofts')."""
    if split not in HELDOUT_SPLITS:
        raise InputError(f"unknown held-out split {split!r}; use one of {', '.join(HELDOUT_SPLITS)} "
                         "(choose recipes on 'val'; report 'test' and 'lofts' once)")
    return f"ava-{split}", f"cpc-{split}"


def ensure_sets(root, preset: str = "cpu", which=("ava-train", "cpc-train", "ava-test", "cpc-test"),
                quick: bool = QUICK, progress: bool = True) -> dict[str, Path]:
    """Generate the synthetic sets a recipe needs under ``root`` (reused when they were made from
    the same scenes, refused when from others)."""
    from .datagen import make_ava_like, make_cpc_like

    r = recipe(preset, quick)["data"]
    held = HELDOUT_QUICK if quick else HELDOUT
    paths = data_paths(root)
    unknown = sorted(set(which) - set(paths))
    if unknown:
        raise InputError(f"unknown set(s) {unknown}; known: {', '.join(SET_NAMES)}")
    kw = dict(progress=progress)
    jobs = {
        "ava-train": lambda p: make_ava_like(p, r["ava_n"], TRAIN_SPLIT, DATA_SEED, r["size"], **kw),
        "cpc-train": lambda p: make_cpc_like(p, r["cpc_n"], TRAIN_SPLIT, DATA_SEED, tuple(r["cpc_size"]), **kw),
    }
    for name, (split, seed) in HELDOUT_SPLITS.items():
        jobs[f"ava-{name}"] = lambda p, sp=split, sd=seed: make_ava_like(p, held["ava_n"], sp, sd, r["size"], **kw)
        jobs[f"cpc-{name}"] = lambda p, sp=split, sd=seed: make_cpc_like(p, held["cpc_n"], sp, sd,
                                                                          tuple(r["cpc_size"]), **kw)
    for k in which:
        jobs[k](paths[k])
    return {k: paths[k] for k in which}


def train_recipe(preset: str, out, data_root=None, resume: bool = False, modes=("full", "ven"),
                 iterations: int | None = None, progress: bool = True, device=None, quick: bool = QUICK,
                 stop_after: int | None = None, threads: int | None = None, overwrite: bool = False,
                 lr: float | None = None, warmup: int | None = None,
                 init: str | None = None) -> dict:
    """Train ``modes`` into ``out/ours`` and ``out/ven`` on sets from the apartments/train
    scenes. A folder that holds a run needs ``resume`` or ``overwrite``; that is checked for
    every mode before any set is generated. ``lr``, ``warmup`` and ``init`` (a saved model to
    start from: fine-tuning) override the recipe's."""
    from .data import AVADataset, CPCDataset
    from .train import check_run_dir, train, weights_file

    out = Path(out)
    data_root = Path(data_root) if data_root else out / "data"
    r = recipe(preset, quick)
    cfgs = {}
    for mode in modes:
        over = {k: v for k, v in (("iterations", None if iterations is None else int(iterations)),
                                   ("threads", threads), ("lr", lr), ("warmup", warmup), ("init", init))
                if v is not None}
        cfg = dataclasses.replace(r["train"], mode=mode, **over)
        cfgs[mode] = cfg
        check_run_dir(weights_file(cfg, out / ("ours" if mode == "full" else "ven")), resume, overwrite)
    if init is not None and not Path(init).is_file():
        raise MissingFileError(f"--init {init}: no such file; give a saved aesthetic model, e.g. "
                               "autophoto/weights/aesthetic-cpu.pt")
    paths = ensure_sets(data_root, preset, ("ava-train", "cpc-train"), quick=quick, progress=progress)
    cpc = CPCDataset(paths["cpc-train"], cache_images=10**6)
    ava = AVADataset(paths["ava-train"], cache_images=10**6)
    results = {}
    for mode, cfg in cfgs.items():
        sub = out / ("ours" if mode == "full" else "ven")
        cmd = f"autophoto aesthetics train --preset {preset} --out {out}"
        if modes != ("full", "ven"):
            cmd += f" --mode {modes[0] if len(modes) == 1 else 'both'}"
        if data_root != out / "data":
            cmd += f" --data {data_root}"
        for flag, v in (("--iterations", iterations), ("--lr", lr), ("--warmup", warmup), ("--init", init)):
            if v is not None:
                cmd += f" {flag} {v}"
        extra = {"command": cmd,
                 "data_sets": {k: str(v) for k, v in paths.items()}, "recipe_data": r["data"]}
        results[mode] = train(cfg, cpc, ava if mode == "full" else None, sub, resume=resume, progress=progress,
                              device=device, card_extra=extra, stop_after=stop_after, overwrite=overwrite)
    return results


def evaluate_weights(weights: dict[str, str | Path], data_root, preset: str = "cpu", quick: bool = QUICK,
                     pixel_baseline: bool = True, progress: bool = True, seed: int = 0, split: str = "test",
                     ) -> dict:
    """Table I for each ``{name: weights path}`` (+ the pixel baseline) on the held-out sets of
    ``split``: 'val' (apartments/val: make recipe choices here), 'test' (apartments/test) or
    'lofts' (lofts/test, the unseen family)."""
    from .evaluate import load_heldout, model_score_fn, pixel_baseline_fn, table1

    ava_name, cpc_name = heldout_names(split)
    need = (ava_name, cpc_name) + (("ava-train",) if pixel_baseline else ())
    paths = ensure_sets(data_root, preset, need, quick=quick, progress=progress)
    held = load_heldout(paths[ava_name], paths[cpc_name])
    res = {}
    for name, w in weights.items():
        res[name] = table1(model_score_fn(w), held, seed=seed)
    if pixel_baseline:
        res["pixel statistics"] = table1(pixel_baseline_fn(paths["ava-train"]), held, seed=seed)
    return res


def ship(run_dir, data_root=None, dest=None, preset: str = "cpu", progress: bool = True, ven=None,
         notes: dict | None = None, name: str | None = None,
         splits: tuple = ("test",)) -> dict:
    """Evaluate a finished training run (ours and VEN-like) on the held-out sets, write
    Table I into both cards, and copy the weights and cards to ``dest`` (the package's
    ``weights/`` folder by default). Returns the Table I results on 'test' (every split's are in
    the cards' ``table1_by_split``).

    ``ven``: the VEN-like weights to ship beside ours when they come from another run
    (default ``run_dir/ven``; False: ours only). ``notes``: ``{"ours": text, "VEN-like": text}``
    added to the cards as ``notes`` (how the run went, e.g. a wall time measured on a shared
    CPU). ``name``: the shipped file's stem for ours (default ``aesthetic-{preset}``). ``splits``: held-out splits for
    Table I ('val', 'test', 'lofts'); the card's ``table1`` is that of 'test'. Each file is
    written by :func:`autophoto.cards.ship` (never over a file autophoto did not ship)."""
    import torch

    from .._io import atomic_write
    from ..cards import ship as ship_artifact
    from .evaluate import format_table
    from .model import load_weights, weights_payload

    run_dir = Path(run_dir)
    data_root = Path(data_root) if data_root else run_dir / "data"
    dest = Path(dest) if dest else WEIGHTS_DIR
    files = {"ours": run_dir / "ours" / f"aesthetic-{preset}.pt"}
    if ven is not False:
        files["VEN-like"] = Path(ven) if ven else run_dir / "ven" / f"aesthetic-{preset}-ven.pt"
    names = {"ours": name or f"aesthetic-{preset}", "VEN-like": (name or f"aesthetic-{preset}") + "-ven"}
    notes = dict(notes or {})
    if set(notes) - set(files):
        raise InputError(f"notes are for {sorted(files)}, got {sorted(notes)}")
    splits = tuple(splits)
    for sp in splits:
        heldout_names(sp)  # an unknown split fails here, before any work
    if "test" not in splits:
        raise InputError("splits must include 'test' (the card's table1)")
    for f in files.values():
        if not f.exists():
            raise MissingFileError(f"{f} missing: finish training first (autophoto aesthetics train --preset {preset} "
                                   f"--out {run_dir} --resume)")
    order = {k: files[k] for k in ("VEN-like", "ours") if k in files}
    by_split = {sp: evaluate_weights(order, data_root, preset=preset, quick=False, progress=progress, split=sp)
                for sp in splits}
    res = by_split["test"]
    table = format_table(res)
    dest.mkdir(parents=True, exist_ok=True)
    for key, f in files.items():
        model = load_weights(f)
        card = dict(model.card or {})
        if key in notes:
            card["notes"] = str(notes[key])
        card["table1"] = {k: res[k] for k in res}
        card["table1_markdown"] = table
        if len(splits) > 1:
            card["table1_by_split"] = {sp: {k: r[k] for k in r} for sp, r in by_split.items()}
            card["choices_made_on"] = VAL_SPLIT
        card["heldout"] = {"ava": str(data_root / "ava-test"), "cpc": str(data_root / "cpc-test"),
                           "split": TEST_SPLIT, "sizes": HELDOUT,
                           "splits": {sp: HELDOUT_SPLITS[sp][0] for sp in splits}}
        # the card inside the file is the JSON card less its SHA-256 (which it cannot hold)
        ship_artifact("aesthetic", lambda f, embedded, m=model: torch.save(weights_payload(m, embedded), f),
                      dest / f"{names[key]}.pt", card)
    log = (run_dir / "ours" / "train_log.csv").read_bytes()
    atomic_write(dest / f"{names['ours']}-train_log.csv", lambda f: f.write(log))
    return res
