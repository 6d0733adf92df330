"""Synthetic AVA-like and CPC-like sets, written in the real datasets' layouts.

``make_ava_like(out, n, split)`` renders ``n`` views at random navigable poses of the split's
scenes (spread evenly over them), lets a :class:`~autophoto.aesthetics.rater.Panel` vote
(about 200 votes an image, varied) and writes::

    out/AVA.txt          index, image id, votes for 1..10, tag 1 = room type, tag 2 = 0,
                         challenge id = scene seed
    out/tags.txt         the room types with their ids (the same ids in every set)
    out/images/<id>.jpg  JPEG, quality 95
    out/views.jsonl      sidecar (ignored by the AVA loader): scene, pose, room, noiseless
                         score, furniture share and every term of each image
    out/meta.json        how the set was made (split, seed, size, rater and panel hashes)

``make_cpc_like(out, n, split)`` renders wide views (hfov 115 degrees, 192x144 by default),
draws 24 crops each (a few near-full, the rest at linear scale 0.5-0.95 and varied aspect
ratios), has ``n_annotators`` panel raters score each crop on CPC's 1..5 scale, and writes
``images/<name>.jpg``, ``CollectedAnnotationsRaw/<name>.jpg.txt`` (a JSON string holding
``{"scores", "bboxes"}``), a ``views.jsonl`` sidecar with the noiseless crop scores, and
``meta.json``.

Everything is deterministic from ``seed`` (same seed, same machine: byte-identical
annotation files and images); a set is built in a temporary directory and renamed into
place, so a crashed run leaves no half set behind. Re-running with the same arguments on a
complete set returns at once. Held-out sets use ``split='apartments/test'`` (or
``'lofts/test'`` for cross-family evaluation).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from .._io import (  # noqa: F401
    atomic_write,
    foreign_entries,
    is_marked,
    make_temp_dir,
    mark_folder,
    pid_alive,
    reclaim_stale,
    swap_in,
)
from ..errors import InputError, MissingFileError, OutputExistsError
from ..runs import write_text as write_text_atomic  # noqa: F401 - the one atomic text write, re-exported
from ..world.scenes import family_world
from .rater import Panel, compute_terms, crop_view

# Room types as AVA "semantic tags" (fixed ids, so every set shares them).
ROOM_TAGS = ("living", "bedroom", "kitchen", "office", "hallway", "living_zone", "kitchen_zone", "sleeping_zone",
             "dining_zone", "work_zone")
TAG_ID = {k: i + 1 for i, k in enumerate(ROOM_TAGS)}
AVA_FORMAT = "autophoto-ava-like-v1"
CPC_FORMAT = "autophoto-cpc-like-v1"
JPEG_QUALITY = 95
CPC_ASPECTS = (1.0, 4 / 3, 3 / 4, 3 / 2, 2 / 3, 16 / 9)
N_NEAR_FULL = 3  # near-full crops per CPC image


def _r(x, nd: int = 6):
    return round(float(x), nd) + 0.0


def _write_jpeg(path: Path, rgb: np.ndarray) -> None:
    import cv2

    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[:, :, ::-1]), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise RuntimeError(f"could not encode {path}")
    data = buf.tobytes()
    atomic_write(path, lambda f: f.write(data))


def _assign_scenes(n: int, n_scenes: int) -> np.ndarray:
    """Scene index of each of n items, spread evenly (n < n_scenes: evenly spaced scenes)."""
    return (np.arange(n) * n_scenes) // n


def room_of(scene, navigator, pose) -> tuple[str, str]:
    """(room name, room kind) of the room a pose stands in (nearest room if on a wall line)."""
    name = navigator.room_at(pose.x, pose.y)
    rooms = {r.name: r for r in scene.rooms}
    if name is None:
        name = min(scene.rooms, key=lambda r: math.hypot(r.center[0] - pose.x, r.center[1] - pose.y)).name
    return name, rooms[name].kind


def _check_n(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"n must be a positive integer, got {n!r}")
    return int(n)


def _prepare(out, meta: dict, overwrite: bool):
    """The temporary build directory, or None when ``out`` already holds this exact set."""
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):  # an empty folder is a new one
        _check_ours(out)
        mp = out / "meta.json"
        if mp.is_file():
            try:
                old = json.loads(mp.read_text())
            except (OSError, ValueError):  # not JSON, not text: not this set
                old = None
            if old == meta:
                return None
            if not overwrite and isinstance(old, dict) and old.get("scene_hashes") != meta.get("scene_hashes"):
                raise OutputExistsError(
                    f"{out} holds a set made from other scenes than these (their content hashes differ: "
                    f"{'a set made before sets were keyed by scene' if 'scene_hashes' not in old else 'the world or the generator changed'}); "
                    "pass overwrite=True (--overwrite) to rebuild it from today's scenes, or choose another --out")
        if not overwrite:
            raise OutputExistsError(f"{out} exists and does not hold this set (different arguments or incomplete); "
                                    "choose another --out or pass overwrite=True (--overwrite)")
    out.parent.mkdir(parents=True, exist_ok=True)
    reclaim_stale(out.parent, target=out.name)  # this set's half-built copies of killed runs, nothing else
    return make_temp_dir(out.parent, "building", out.name, "data set")


def _check_ours(out: Path) -> None:
    """Refuse an ``out`` that is not a set autophoto made (marked, or the ``meta.json`` of a set of
    an earlier autophoto, which is marked now): nothing of the user's is replaced."""
    if not out.is_dir():
        raise OutputExistsError(f"--out {out} is a file, not a folder; choose a folder for the set")
    if is_marked(out) or not foreign_entries(out):
        return
    try:
        legacy = json.loads((out / "meta.json").read_text(encoding="utf-8")).get("format") in (AVA_FORMAT, CPC_FORMAT)
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        legacy = False
    if not legacy:
        other = foreign_entries(out)
        raise OutputExistsError(f"--out {out} holds files autophoto did not make ({', '.join(other[:5])}), so it is "
                                "not replaced; choose a new or empty folder for the set")
    mark_folder(out, "data set")


def _finish(tmp: Path, out) -> None:
    swap_in(tmp, Path(out))


def split_scene_seeds(split: str, max_scenes: int | None = None) -> tuple[str, tuple[int, ...]]:
    """(family, seeds) of a split; with ``max_scenes``, that many seeds evenly spaced over it."""
    from ..world import split_seeds

    family, seeds = split_seeds(split)
    if max_scenes is not None:
        if isinstance(max_scenes, bool) or not isinstance(max_scenes, (int, np.integer)) or max_scenes < 1:
            raise InputError(f"max_scenes must be a positive integer or None, got {max_scenes!r}")
        if max_scenes < len(seeds):
            pick = np.unique(np.round(np.linspace(0, len(seeds) - 1, int(max_scenes))).astype(int))
            seeds = tuple(seeds[i] for i in pick)
    return family, tuple(seeds)


def scene_hashes(family: str, seeds, world: int | None = None) -> list[str]:
    """The content hash of every scene a set is drawn from: the key that makes a set made from
    other scenes (a changed generator, another world) fail to match instead of being reused."""
    from ..world import make_scene

    return [make_scene(family, int(s), world).hash for s in seeds]


def _iter_scene_poses(split: str, n: int, seed: int, max_scenes: int | None = None, world: int | None = None):
    """Yield (item index, scene, navigator, pose), spread evenly over the split's scenes."""
    from ..world import make_scene
    from ..world.navigation import Navigator

    family, seeds = split_scene_seeds(split, max_scenes)
    assign = _assign_scenes(n, len(seeds))
    for k, s in enumerate(seeds):
        items = np.flatnonzero(assign == k)
        if not items.size:
            continue
        scene = make_scene(family, s, world)
        nav = Navigator(scene)
        rng = np.random.default_rng([int(seed), int(s), 0xA7A])
        for i in items:
            yield int(i), scene, nav, nav.sample_pose(rng)


def _panel_meta(panel: Panel) -> dict:
    return {"hash": panel.hash, "base_rater_hash": panel.base_rater.hash, **panel.params}


# ------------------------------------------------------------------------------ AVA-like
def make_ava_like(out, n: int, split: str = "apartments/train", seed: int = 0, size: int = 128,
                  panel: Panel | None = None, votes: tuple = (200, 0.35), max_scenes: int | None = None,
                  overwrite: bool = False, progress: bool = True, world: int | None = None) -> dict:
    """Write an AVA-like set of ``n`` rendered views (see the module docstring).

    ``votes = (median, log_sd)``: the number of votes of an image is
    ``clip(round(median * exp(log_sd * z)), 20, 1000)`` (AVA: about 200 an image, 78-549).
    ``panel`` defaults to ``Panel()`` (the same simulated population for every set).
    ``max_scenes`` limits the set to that many scenes evenly spaced over the split (quick sets).
    ``world``: leave it (the homes as autophoto builds them); 1 builds the frozen first looks the
    chain's pretraining stage uses (:data:`autophoto.world.scenes.WORLDS`, :func:`main`).
    ``meta.json`` records the scenes' content hashes, so an existing set is reused only when it
    was made from exactly these scenes.
    Returns a summary with the output path and the generation speed (views/s).
    """
    from .._progress import tqdm
    from ..world.render import Renderer

    n = _check_n(n)
    family, seeds = split_scene_seeds(split, max_scenes)
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not 16 <= size <= 1024:
        raise InputError(f"size must be an integer in [16, 1024], got {size!r}")
    med, lsd = float(votes[0]), float(votes[1])
    if not (med >= 1 and lsd >= 0):
        raise InputError(f"votes must be (median >= 1, log_sd >= 0), got {votes!r}")
    panel = panel if panel is not None else Panel()
    world = family_world(family, world)
    meta = {"format": AVA_FORMAT, "split": split, "family": family, "scene_seeds": list(seeds), "world": world,
            "scene_hashes": scene_hashes(family, seeds, world), "n": n, "seed": int(seed), "size": int(size),
            "votes": [med, lsd], "panel": _panel_meta(panel), "tags": {str(v): k for k, v in TAG_ID.items()},
            "jpeg_quality": JPEG_QUALITY}
    t0 = time.perf_counter()
    tmp = _prepare(out, meta, overwrite)
    if tmp is None:
        return {"out": str(out), "n": n, "skipped": True, "seconds": 0.0, "views_per_s": float("nan")}
    (tmp / "images").mkdir()
    lines, side = [None] * n, [None] * n
    renderers: dict = {}
    try:
        bar = tqdm(total=n, desc=f"ava-like {split}", disable=not progress)
        for i, scene, nav, pose in _iter_scene_poses(split, n, seed, max_scenes, world):
            if scene.name not in renderers:
                for r in renderers.values():
                    r.close()
                renderers = {scene.name: Renderer(scene, size, size)}
            view = renderers[scene.name].render(pose)
            terms = compute_terms(view)
            score = panel.base_rater.score_from_terms(terms)
            rng = np.random.default_rng([int(seed), i, 0xB07E])
            nv = int(np.clip(round(med * math.exp(lsd * rng.normal())), 20, 1000))
            counts = panel.votes(terms, nv, rng)
            room, kind = room_of(scene, nav, pose)
            image_id = i + 1
            _write_jpeg(tmp / "images" / f"{image_id}.jpg", view.rgb)
            lines[i] = " ".join(str(int(v)) for v in (i + 1, image_id, *counts, TAG_ID[kind], 0, scene.seed))
            side[i] = {"image_id": image_id, "index": i + 1, "family": scene.family, "scene_seed": scene.seed,
                       "scene_hash": scene.hash, "pose": pose.to_dict(), "room": room, "room_kind": kind,
                       "genre": TAG_ID[kind], "score": _r(score), "subject_share": _r(terms["subject_share"]),
                       "n_votes": nv, "mean_vote": _r(sum((k + 1) * c for k, c in enumerate(counts)) / nv),
                       "terms": {k: _r(v) for k, v in terms.items()}}
            bar.update(1)
        bar.close()
    finally:
        for r in renderers.values():
            r.close()
    write_text_atomic(tmp / "AVA.txt", "\n".join(lines) + "\n")
    write_text_atomic(tmp / "tags.txt", "".join(f"{v} {k}\n" for k, v in TAG_ID.items()))
    write_text_atomic(tmp / "views.jsonl", "".join(json.dumps(s, sort_keys=True) + "\n" for s in side))
    write_text_atomic(tmp / "meta.json", json.dumps(meta, sort_keys=True, indent=1) + "\n")
    _finish(tmp, out)
    dt = time.perf_counter() - t0
    return {"out": str(out), "n": n, "skipped": False, "seconds": dt, "views_per_s": n / dt}


# ------------------------------------------------------------------------------ CPC-like
def crop_boxes(width: int, height: int, n_crops: int, rng: np.random.Generator, n_near_full: int = N_NEAR_FULL,
               scale: tuple = (0.5, 0.95)) -> list[tuple[int, int, int, int]]:
    """CPC-like candidate crops (x1, y1, x2, y2), x2/y2 exclusive, inside the image.

    ``n_near_full`` crops keep 90-100 % of each side. The others have a linear scale
    ``s ~ U(scale)`` (area ``s^2`` of the image's) at an aspect ratio drawn from
    :data:`CPC_ASPECTS`, shrunk to fit when that aspect does not fit, at a uniformly random
    position."""
    boxes = []
    for k in range(n_crops):
        if k < n_near_full:
            bw = width * rng.uniform(0.9, 1.0)
            bh = height * rng.uniform(0.9, 1.0)
        else:
            s = rng.uniform(*scale)
            a = CPC_ASPECTS[int(rng.integers(0, len(CPC_ASPECTS)))]
            bw, bh = s * math.sqrt(width * height * a), s * math.sqrt(width * height / a)
            fit = min(1.0, width / bw, height / bh)
            bw, bh = bw * fit, bh * fit
        bw, bh = max(8, min(int(round(bw)), width)), max(8, min(int(round(bh)), height))
        x1 = int(rng.integers(0, width - bw + 1))
        y1 = int(rng.integers(0, height - bh + 1))
        boxes.append((x1, y1, x1 + bw, y1 + bh))
    return boxes


def make_cpc_like(out, n: int, split: str = "apartments/train", seed: int = 0, size: tuple = (192, 144),
                  hfov_deg: float = 115.0, n_crops: int = 24, n_annotators: int = 6, panel: Panel | None = None,
                  max_scenes: int | None = None, overwrite: bool = False, progress: bool = True,
                  world: int | None = None) -> dict:
    """Write a CPC-like set of ``n`` wide rendered views with ``n_crops`` scored crops each.

    ``size = (width, height)`` of the wide render, ``hfov_deg`` its horizontal field of view.
    Every crop is scored by the same ``n_annotators`` distinct panel raters of that image
    (:meth:`Panel.crop_scores`, integers 1..5). Returns a summary with images/s.
    """
    from .._progress import tqdm
    from ..world.render import Renderer

    n = _check_n(n)
    family, seeds = split_scene_seeds(split, max_scenes)
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise InputError(f"size must be (width, height), got {size!r}") from None
    if not (32 <= w <= 2048 and 32 <= h <= 2048):
        raise InputError(f"size must be within 32..2048 pixels a side, got {size!r}")
    if not 30.0 <= float(hfov_deg) <= 150.0:
        raise InputError(f"hfov_deg must be in [30, 150], got {hfov_deg!r}")
    if isinstance(n_crops, bool) or not isinstance(n_crops, (int, np.integer)) or n_crops < 2:
        raise InputError(f"n_crops must be an integer >= 2, got {n_crops!r}")
    if isinstance(n_annotators, bool) or not isinstance(n_annotators, (int, np.integer)) or n_annotators < 1:
        raise InputError(f"n_annotators must be a positive integer, got {n_annotators!r}")
    panel = panel if panel is not None else Panel()
    world = family_world(family, world)
    meta = {"format": CPC_FORMAT, "split": split, "family": family, "scene_seeds": list(seeds), "world": world,
            "scene_hashes": scene_hashes(family, seeds, world), "n": n, "seed": int(seed), "size": [w, h],
            "hfov_deg": float(hfov_deg), "n_crops": int(n_crops), "n_annotators": int(n_annotators),
            "score_range": [1, 5], "panel": _panel_meta(panel), "jpeg_quality": JPEG_QUALITY}
    t0 = time.perf_counter()
    tmp = _prepare(out, meta, overwrite)
    if tmp is None:
        return {"out": str(out), "n": n, "skipped": True, "seconds": 0.0, "images_per_s": float("nan")}
    (tmp / "images").mkdir()
    (tmp / "CollectedAnnotationsRaw").mkdir()
    side = [None] * n
    renderers: dict = {}
    try:
        bar = tqdm(total=n, desc=f"cpc-like {split}", disable=not progress)
        for i, scene, nav, pose in _iter_scene_poses(split, n, seed, max_scenes, world):
            if scene.name not in renderers:
                for r in renderers.values():
                    r.close()
                renderers = {scene.name: Renderer(scene, w, h, hfov_deg=float(hfov_deg))}
            view = renderers[scene.name].render(pose)
            rng = np.random.default_rng([int(seed), i, 0xC9C])
            boxes = crop_boxes(w, h, int(n_crops), rng)
            crop_terms = [compute_terms(crop_view(view, b)) for b in boxes]
            scores = panel.crop_scores_from_terms(crop_terms, int(n_annotators), rng)
            crops = []
            for b, t in zip(boxes, crop_terms):
                s10 = panel.base_rater.score_from_terms(t)
                crops.append({"bbox": list(b), "score": _r(s10), "expected_cpc": _r(np.clip(
                    3 + panel.crop_gain * (s10 - panel.crop_centre), 1, 5)), "subject_share": _r(t["subject_share"]),
                    "near_share": _r(t["near_share"])})
            name = f"{i + 1:06d}.jpg"
            _write_jpeg(tmp / "images" / name, view.rgb)
            ann = {"scores": scores.tolist(), "bboxes": [list(b) for b in boxes]}
            write_text_atomic(tmp / "CollectedAnnotationsRaw" / f"{name}.txt", json.dumps(json.dumps(ann)))
            room, kind = room_of(scene, nav, pose)
            full = compute_terms(view)
            side[i] = {"name": name, "index": i + 1, "family": scene.family, "scene_seed": scene.seed,
                       "scene_hash": scene.hash, "pose": pose.to_dict(), "room": room, "room_kind": kind,
                       "hfov_deg": float(hfov_deg), "score": _r(panel.base_rater.score_from_terms(full)),
                       "subject_share": _r(full["subject_share"]), "crops": crops}
            bar.update(1)
        bar.close()
    finally:
        for r in renderers.values():
            r.close()
    write_text_atomic(tmp / "views.jsonl", "".join(json.dumps(s, sort_keys=True) + "\n" for s in side))
    write_text_atomic(tmp / "meta.json", json.dumps(meta, sort_keys=True, indent=1) + "\n")
    _finish(tmp, out)
    dt = time.perf_counter() - t0
    return {"out": str(out), "n": n, "skipped": False, "seconds": dt, "images_per_s": n / dt}


def read_sidecar(root) -> list[dict]:
    """The ``views.jsonl`` records of a synthetic set (in image order)."""
    p = Path(root) / "views.jsonl"
    if not p.is_file():
        raise MissingFileError(f"{p}: no sidecar (is {root} a synthetic set made by make_ava_like/make_cpc_like?)")
    out = []
    for i, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        if line.strip():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError as e:
                raise InputError(f"{p}, line {i}: not a JSON record ({e.msg}); regenerate the set") from None
    return out


# ------------------------------------------------------------------------------ the pretraining sets
def build_parser():
    """The parser of :func:`main` (``python -m autophoto.aesthetics.datagen``)."""
    import argparse

    from ..world.scenes import WORLDS

    ap = argparse.ArgumentParser(prog="python -m autophoto.aesthetics.datagen",
                                 description="the synthetic sets of autophoto reproduce's pretraining stages")
    ap.add_argument("kind", choices=("ava-like", "cpc-like"))
    ap.add_argument("--out", required=True)
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--split", default="apartments/train")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--world", type=int, choices=WORLDS, default=None,
                    help="1: the frozen first looks (the pretraining sets); default: the homes as built now")
    ap.add_argument("--size", type=int, default=128, help="ava-like: the square image side (px)")
    ap.add_argument("--width", type=int, default=192, help="cpc-like: the wide render's width (px)")
    ap.add_argument("--height", type=int, default=144, help="cpc-like: the wide render's height (px)")
    ap.add_argument("--quiet", action="store_true")
    return ap


def main(argv=None) -> int:
    """``python -m autophoto.aesthetics.datagen {ava-like,cpc-like} --out DIR --n N [--world 1] ...``:
    what ``autophoto data`` does, with the one extra option of the frozen first looks (``--world
    1``) that ``autophoto reproduce``'s pretraining stages use; not a command of the CLI."""
    ap = build_parser()
    a = ap.parse_args(argv)
    kw = dict(split=a.split, seed=a.seed, progress=not a.quiet, world=a.world)
    try:
        if a.kind == "ava-like":
            res = make_ava_like(a.out, a.n, size=a.size, **kw)
        else:
            res = make_cpc_like(a.out, a.n, size=(a.width, a.height), **kw)
    except (ValueError, FileExistsError) as e:
        print(f"{ap.prog}: error: {e}", flush=True)
        return 2
    print(f"{res['out']}: {'already complete' if res['skipped'] else str(res['n']) + ' images'}")
    return 0



__all__ = ["make_ava_like", "make_cpc_like", "crop_boxes", "room_of", "read_sidecar", "ROOM_TAGS", "TAG_ID",
           "write_text_atomic", "reclaim_stale", "pid_alive"]


if __name__ == "__main__":
    import sys

    sys.exit(main())
