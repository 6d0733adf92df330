"""Loaders for the real AVA and CPC layouts (and the synthetic sets written in them).

* :class:`AVADataset` reads ``AVA.txt`` (15 integers a line: index, image id, the counts of
  votes for scores 1..10 (columns 3-12), semantic tag 1, semantic tag 2 (0 = none),
  challenge id), ``tags.txt`` ("id name" a line) and ``images/<id>.jpg``. An image's mean
  score is ``sum(k n_k) / sum(n_k)``; its genre is semantic tag 1 (0 = untagged).
* :class:`CPCDataset` reads ``images/`` and ``CollectedAnnotationsRaw/<image>.jpg.txt``; each
  annotation file holds a JSON *string* that itself holds JSON,
  ``{"scores": [[one int per crop] per annotator], "bboxes": [[x1, y1, x2, y2] per crop]}``,
  so it is decoded twice. A crop's score is the mean over annotators. Boxes are pixel
  coordinates of the image with x2, y2 exclusive.

Both give ``sample_pairs(n, rng) -> [(preferred RGB, other RGB)]``: AVA pairs are two images
of the same genre, CPC pairs two crops of the same image, whose mean scores differ by at
least ``margin``. Images are read lazily with OpenCV (as RGB uint8) and kept in an optional
LRU cache. Anything malformed raises :class:`DatasetError` naming the file, the line and what
to fix. Nothing here augments images.
"""

from __future__ import annotations

import json
import os
import struct
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DatasetError, InputError  # noqa: F401 - re-exported


# ------------------------------------------------------------------------------ images
def read_rgb(path) -> np.ndarray:
    """An image file as uint8 RGB (H, W, 3); DatasetError when missing or unreadable."""
    import cv2

    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{path}: image file not found")
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise DatasetError(f"{path}: not a readable image (corrupt or unsupported format); replace or remove it")
    return np.ascontiguousarray(img[:, :, ::-1])


def image_size(path) -> tuple[int, int]:
    """(width, height) of a JPEG or PNG from its header (no decoding); falls back to OpenCV."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            head = f.read(26)
            if head[:8] == b"\x89PNG\r\n\x1a\n" and len(head) >= 24:
                w, h = struct.unpack(">II", head[16:24])
                return int(w), int(h)
            if head[:2] == b"\xff\xd8":
                f.seek(2)
                while True:
                    b = f.read(1)
                    while b and b != b"\xff":
                        b = f.read(1)
                    while b == b"\xff":
                        b = f.read(1)
                    if not b:
                        break
                    marker = b[0]
                    if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
                        continue
                    seg = f.read(2)
                    if len(seg) < 2:
                        break
                    length = struct.unpack(">H", seg)[0]
                    if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
                        data = f.read(5)
                        if len(data) < 5:
                            break
                        h, w = struct.unpack(">HH", data[1:5])
                        return int(w), int(h)
                    f.seek(length - 2, os.SEEK_CUR)
    except OSError as e:
        raise DatasetError(f"{path}: cannot read image ({e})") from None
    img = read_rgb(path)
    return img.shape[1], img.shape[0]


class _ImageCache:
    def __init__(self, size: int):
        if not isinstance(size, (int, np.integer)) or size < 0:
            raise InputError(f"cache_images must be an integer >= 0, got {size!r}")
        self.size = int(size)
        self._d: OrderedDict = OrderedDict()

    def get(self, path) -> np.ndarray:
        key = str(path)
        if key in self._d:
            self._d.move_to_end(key)
            return self._d[key]
        img = read_rgb(path)
        if self.size:
            self._d[key] = img
            if len(self._d) > self.size:
                self._d.popitem(last=False)
        return img


def _check_margin(margin) -> float:
    if not isinstance(margin, (int, float, np.floating, np.integer)) or not np.isfinite(margin) or margin < 0:
        raise InputError(f"margin must be a finite number >= 0, got {margin!r}")
    return float(margin)


def _sorted_groups(keys: np.ndarray, values: np.ndarray) -> dict:
    """{key: (indices sorted by value, sorted values)}."""
    out = {}
    for k in np.unique(keys):
        idx = np.flatnonzero(keys == k)
        idx = idx[np.argsort(values[idx], kind="stable")]
        out[k.item() if hasattr(k, "item") else k] = (idx, values[idx])
    return out


def _draw_partner(idx, vals, i_pos, margin, rng):
    """A random member of a sorted group whose value is at least ``margin`` from member ``i_pos``'s."""
    v, n = vals[i_pos], len(vals)
    if margin == 0:
        cand = np.delete(np.arange(n), i_pos)
    else:
        lo = int(np.searchsorted(vals, v - margin, side="right"))  # vals[:lo] <= v - margin
        hi = int(np.searchsorted(vals, v + margin, side="left"))  # vals[hi:] >= v + margin
        cand = np.concatenate([np.arange(0, lo), np.arange(hi, n)])
    if cand.size == 0:
        return None
    return int(idx[int(cand[int(rng.integers(0, cand.size))])])


# ------------------------------------------------------------------------------ AVA
@dataclass(frozen=True)
class AVARecord:
    """One line of AVA.txt: the image id, its vote counts for scores 1-10, its semantic tags and challenge."""
    index: int
    image_id: int
    counts: tuple  # votes for scores 1..10
    tag1: int
    tag2: int
    challenge: int
    line: int  # line number in AVA.txt (1-based)

    @property
    def n_votes(self) -> int:
        return int(sum(self.counts))

    @property
    def mean(self) -> float:
        """sum(k n_k) / sum(n_k)."""
        return float(sum((k + 1) * c for k, c in enumerate(self.counts)) / self.n_votes)

    @property
    def genre(self) -> int:
        return self.tag1


AVA_COLUMNS = ("index", "image id") + tuple(f"votes for {k}" for k in range(1, 11)) + (
    "semantic tag 1", "semantic tag 2", "challenge id")


def read_tags(path) -> dict[int, str]:
    """tags.txt: ``id name`` a line (the name may hold spaces) -> {id: name}."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{path}: tags file not found (it lists the semantic tags, 'id name' a line)")
    tags: dict[int, str] = {}
    with open(path, encoding="utf-8", errors="replace") as f:
        for ln, raw in enumerate(f, 1):
            line = raw.strip()
            if not line:
                continue
            parts = line.split(None, 1)
            try:
                tid = int(parts[0])
            except ValueError:
                raise DatasetError(f"{path}:{ln}: expected 'id name' with an integer id, got {line!r}") from None
            if len(parts) < 2 or not parts[1].strip():
                raise DatasetError(f"{path}:{ln}: tag {tid} has no name; write 'id name'")
            if tid in tags:
                raise DatasetError(f"{path}:{ln}: tag id {tid} is defined twice (first as {tags[tid]!r})")
            tags[tid] = parts[1].strip()
    return tags


def read_ava_txt(path) -> list[AVARecord]:
    """Parse AVA.txt strictly (15 integers a line, at least one vote, unique image ids)."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{path}: AVA.txt not found")
    recs: list[AVARecord] = []
    seen: dict[int, int] = {}
    with open(path, encoding="utf-8", errors="replace") as f:
        for ln, raw in enumerate(f, 1):
            parts = raw.split()
            if not parts:
                continue
            if len(parts) != 15:
                raise DatasetError(
                    f"{path}:{ln}: expected 15 integers (index, image id, 10 vote counts for scores 1..10, "
                    f"semantic tag 1, semantic tag 2, challenge id), got {len(parts)} fields: {raw.strip()[:120]!r}")
            vals = []
            for c, tok in enumerate(parts):
                try:
                    vals.append(int(tok))
                except ValueError:
                    raise DatasetError(f"{path}:{ln}: column {c + 1} ({AVA_COLUMNS[c]}) is not an integer: {tok!r}") \
                        from None
            counts = tuple(vals[2:12])
            if any(x < 0 for x in counts):
                raise DatasetError(f"{path}:{ln}: negative vote count in columns 3-12: {counts}")
            if sum(counts) == 0:
                raise DatasetError(f"{path}:{ln}: image {vals[1]} has zero votes (columns 3-12); drop the line")
            if vals[12] < 0 or vals[13] < 0:
                raise DatasetError(f"{path}:{ln}: negative semantic tag ({vals[12]}, {vals[13]})")
            if vals[1] in seen:
                raise DatasetError(f"{path}:{ln}: image id {vals[1]} already listed on line {seen[vals[1]]}")
            seen[vals[1]] = ln
            recs.append(AVARecord(vals[0], vals[1], counts, vals[12], vals[13], vals[14], ln))
    if not recs:
        raise DatasetError(f"{path}: no records")
    return recs


class AVADataset:
    """The AVA layout: ``root/AVA.txt``, ``root/tags.txt``, ``root/<images_dir>/<id>.jpg``.

    ``missing='error'`` (default) refuses a listing whose image files are not all present;
    ``'skip'`` drops those records (``self.skipped`` lists their image ids). Semantic tags
    other than 0 must be defined in tags.txt. Pairs are drawn within the same genre
    (semantic tag 1); untagged images (tag 0) form their own genre unless
    ``pair_untagged=False``.
    """

    def __init__(self, root, margin: float = 0.5, images_dir: str = "images", missing: str = "error",
                 cache_images: int = 0, pair_untagged: bool = True):
        self.root = Path(root)
        self.margin = _check_margin(margin)
        if missing not in ("error", "skip"):
            raise InputError(f"missing must be 'error' or 'skip', got {missing!r}")
        if not self.root.is_dir():
            raise DatasetError(f"{self.root}: AVA root directory not found")
        self.images_dir = self.root / images_dir
        if not self.images_dir.is_dir():
            raise DatasetError(f"{self.images_dir}: images directory not found (images/<id>.jpg)")
        self.tags = read_tags(self.root / "tags.txt")
        recs = read_ava_txt(self.root / "AVA.txt")
        for r in recs:
            for c, t in ((13, r.tag1), (14, r.tag2)):
                if t != 0 and t not in self.tags:
                    raise DatasetError(f"{self.root / 'AVA.txt'}:{r.line}: semantic tag {t} (column {c}) is not in "
                                       f"{self.root / 'tags.txt'}; add it there or fix the line")
        present, self.skipped = [], []
        for r in recs:
            (present if self.image_path(r.image_id).is_file() else self.skipped).append(r)
        if self.skipped and missing == "error":
            ids = ", ".join(str(r.image_id) for r in self.skipped[:5])
            raise DatasetError(
                f"{self.images_dir}: {len(self.skipped)} of {len(recs)} images listed in AVA.txt are missing "
                f"(e.g. {ids}.jpg; first on line {self.skipped[0].line}); add them or pass missing='skip'")
        self.skipped = [r.image_id for r in self.skipped]
        if not present:
            raise DatasetError(f"{self.images_dir}: none of the images listed in AVA.txt exist")
        self.records = present
        self.means = np.array([r.mean for r in present])
        self.genres = np.array([r.tag1 for r in present])
        self.pair_untagged = bool(pair_untagged)
        self._groups = {g: v for g, v in _sorted_groups(self.genres, self.means).items()
                        if (g != 0 or self.pair_untagged) and len(v[0]) >= 2}
        self._pool = [(g, p) for g, (idx, _) in self._groups.items() for p in range(len(idx))]
        self._cache = _ImageCache(cache_images)

    def __len__(self) -> int:
        return len(self.records)

    def __getitem__(self, i: int) -> AVARecord:
        return self.records[i]

    def image_path(self, image_id: int) -> Path:
        return self.images_dir / f"{image_id}.jpg"

    def image(self, i: int) -> np.ndarray:
        """RGB uint8 of record ``i``."""
        return self._cache.get(self.image_path(self.records[i].image_id))

    def genre_name(self, tag: int) -> str:
        return "(none)" if tag == 0 else self.tags[tag]

    def describe(self) -> dict:
        """What a model card records of this set: where, how many images, genres, margin."""
        return {"format": "AVA", "root": str(self.root), "images": len(self.records), "skipped": len(self.skipped),
                "genres": {self.genre_name(int(g)): int((self.genres == g).sum()) for g in np.unique(self.genres)},
                "margin": self.margin, "mean_score": round(float(self.means.mean()), 4)}

    def sample_pair_indices(self, n: int, rng: np.random.Generator, max_tries: int = 100) -> np.ndarray:
        """(n, 2) record indices (preferred, other): same genre, means at least ``margin`` apart.

        An image is drawn uniformly among those in pairable genres, then a partner uniformly
        among its genre's images far enough in mean score."""
        if not isinstance(n, (int, np.integer)) or n < 0:
            raise InputError(f"n must be an integer >= 0, got {n!r}")
        if not self._pool:
            raise DatasetError(f"{self.root}: no genre holds two images to pair (untagged images pair only with "
                               f"pair_untagged=True); add images")
        out = np.zeros((int(n), 2), dtype=np.int64)
        for k in range(int(n)):
            for _ in range(max_tries):
                g, p = self._pool[int(rng.integers(0, len(self._pool)))]
                idx, vals = self._groups[g]
                j = _draw_partner(idx, vals, p, self.margin, rng)
                if j is not None:
                    i = int(idx[p])
                    out[k] = (i, j) if self.means[i] >= self.means[j] else (j, i)
                    break
            else:
                raise DatasetError(f"{self.root}: found no pair of images of one genre whose mean scores differ by "
                                   f">= {self.margin} in {max_tries} tries; lower the margin")
        return out

    def sample_pairs(self, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
        """n pairs (preferred RGB, other RGB) of images of one genre, means >= margin apart."""
        return [(self.image(int(i)), self.image(int(j))) for i, j in self.sample_pair_indices(n, rng)]


# ------------------------------------------------------------------------------ CPC
@dataclass(frozen=True)
class CPCRecord:
    """One image of the CPC annotations: its crops (x1, y1, x2, y2, end-exclusive) and every annotator's
    score of each crop."""
    name: str  # image file name, e.g. '000001.jpg'
    bboxes: np.ndarray  # (n_crops, 4) int: x1, y1, x2, y2 (x2, y2 exclusive)
    scores: np.ndarray  # (n_annotators, n_crops) as written in the file
    size: tuple  # (width, height) of the image

    @property
    def mean(self) -> np.ndarray:
        """Each crop's score: the mean over annotators."""
        return self.scores.mean(axis=0)


def parse_cpc_annotation(text: str, path, image_size_wh=None, n_crops: int | None = None, bbox_slack: int = 0):
    """Decode one CPC annotation file (a JSON string holding JSON) -> (bboxes, scores).

    A file holding the JSON object directly (decoded once) is accepted too."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        raise DatasetError(f"{path}:{e.lineno}: bad JSON ({e.msg}); the file must hold a JSON string of JSON") from None
    if isinstance(obj, str):
        try:
            obj = json.loads(obj)
        except json.JSONDecodeError as e:
            raise DatasetError(f"{path}:1: the JSON string does not hold valid JSON ({e.msg} at char {e.pos})") \
                from None
    if not isinstance(obj, dict) or "scores" not in obj or "bboxes" not in obj:
        raise DatasetError(f"{path}:1: expected an object with 'scores' and 'bboxes', got "
                           f"{type(obj).__name__}{' with keys ' + str(sorted(obj)) if isinstance(obj, dict) else ''}")
    bb, sc = obj["bboxes"], obj["scores"]
    if not isinstance(bb, list) or not bb:
        raise DatasetError(f"{path}:1: 'bboxes' must be a non-empty list of [x1, y1, x2, y2]")
    if n_crops is not None and len(bb) != n_crops:
        raise DatasetError(f"{path}:1: {len(bb)} bboxes, expected {n_crops}")
    boxes = []
    for k, b in enumerate(bb):
        if not (isinstance(b, list) and len(b) == 4 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                            for v in b)):
            raise DatasetError(f"{path}:1: bbox {k} must be 4 numbers [x1, y1, x2, y2], got {b!r}")
        x1, y1, x2, y2 = (int(round(v)) for v in b)
        if image_size_wh is not None:
            w, h = image_size_wh
            if x1 < -bbox_slack or y1 < -bbox_slack or x2 > w + bbox_slack or y2 > h + bbox_slack or x2 <= x1 \
                    or y2 <= y1:
                raise DatasetError(f"{path}:1: bbox {k} {b} is outside the {w}x{h} image or empty (need 0 <= x1 < x2 "
                                   f"<= {w}, 0 <= y1 < y2 <= {h}; bbox_slack={bbox_slack})")
            x1, y1, x2, y2 = max(x1, 0), max(y1, 0), min(x2, w), min(y2, h)
        boxes.append((x1, y1, x2, y2))
    if not isinstance(sc, list) or not sc:
        raise DatasetError(f"{path}:1: 'scores' must be a non-empty list (one list of {len(bb)} scores per annotator)")
    rows = []
    for a, row in enumerate(sc):
        if not isinstance(row, list) or len(row) != len(bb):
            n = len(row) if isinstance(row, list) else type(row).__name__
            raise DatasetError(f"{path}:1: annotator {a} has {n} scores; expected one per bbox ({len(bb)})")
        for k, v in enumerate(row):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise DatasetError(f"{path}:1: annotator {a}, crop {k}: score {v!r} is not a number")
        rows.append(row)
    return np.array(boxes, dtype=np.int64), np.array(rows, dtype=np.float64)


class CPCDataset:
    """The CPC layout: ``root/images/<name>.jpg`` and ``root/CollectedAnnotationsRaw/<name>.jpg.txt``.

    Every image with an annotation file is loaded (``missing='error'``: an annotation without
    its image is an error; ``'skip'`` drops it). ``n_crops`` (default: any, the real CPC has
    24) fixes the number of crops per image. Pairs are two crops of one image whose mean
    scores differ by at least ``margin``; the arrays are the crops.
    """

    def __init__(self, root, margin: float = 0.5, n_crops: int | None = None, missing: str = "error",
                 bbox_slack: int = 0, cache_images: int = 0):
        self.root = Path(root)
        self.margin = _check_margin(margin)
        if missing not in ("error", "skip"):
            raise InputError(f"missing must be 'error' or 'skip', got {missing!r}")
        self.images_dir = self.root / "images"
        self.ann_dir = self.root / "CollectedAnnotationsRaw"
        for d in (self.images_dir, self.ann_dir):
            if not d.is_dir():
                raise DatasetError(f"{d}: directory not found (CPC layout: images/ and CollectedAnnotationsRaw/)")
        files = sorted(p for p in self.ann_dir.iterdir() if p.name.endswith(".txt"))
        if not files:
            raise DatasetError(f"{self.ann_dir}: no annotation files (<image>.jpg.txt)")
        self.records: list[CPCRecord] = []
        self.skipped: list[str] = []
        for p in files:
            name = p.name[: -len(".txt")]
            img = self.images_dir / name
            if not img.is_file():
                if missing == "skip":
                    self.skipped.append(name)
                    continue
                raise DatasetError(f"{p}: its image {img} is missing; add it or pass missing='skip'")
            wh = image_size(img)
            boxes, scores = parse_cpc_annotation(p.read_text(encoding="utf-8", errors="replace"), p, wh, n_crops,
                                                 bbox_slack)
            self.records.append(CPCRecord(name, boxes, scores, wh))
        if not self.records:
            raise DatasetError(f"{self.root}: no annotated image exists")
        all_scores = np.concatenate([r.scores.ravel() for r in self.records])
        self.score_range = (float(all_scores.min()), float(all_scores.max()))
        self._groups = []
        for r in self.records:
            m = r.mean
            order = np.argsort(m, kind="stable")
            self._groups.append((order, m[order]))
        self._cache = _ImageCache(cache_images)

    def __len__(self) -> int:
        return len(self.records)

    def __getitem__(self, i: int) -> CPCRecord:
        return self.records[i]

    def image(self, i: int) -> np.ndarray:
        return self._cache.get(self.images_dir / self.records[i].name)

    def describe(self) -> dict:
        """What a model card records of this set: where, how many images and crops, margin."""
        return {"format": "CPC", "root": str(self.root), "images": len(self.records), "skipped": len(self.skipped),
                "crops": int(sum(len(r.bboxes) for r in self.records)), "margin": self.margin,
                "score_range": list(self.score_range)}

    def crop(self, i: int, k: int) -> np.ndarray:
        """Crop ``k`` of image ``i`` (RGB uint8)."""
        x1, y1, x2, y2 = self.records[i].bboxes[k]
        return np.ascontiguousarray(self.image(i)[y1:y2, x1:x2])

    def sample_pair_indices(self, n: int, rng: np.random.Generator, max_tries: int = 100) -> np.ndarray:
        """(n, 3) rows (image, preferred crop, other crop), means >= margin apart."""
        if not isinstance(n, (int, np.integer)) or n < 0:
            raise InputError(f"n must be an integer >= 0, got {n!r}")
        out = np.zeros((int(n), 3), dtype=np.int64)
        for t in range(int(n)):
            for _ in range(max_tries):
                i = int(rng.integers(0, len(self.records)))
                idx, vals = self._groups[i]
                p = int(rng.integers(0, len(idx)))
                j = _draw_partner(idx, vals, p, self.margin, rng)
                if j is not None:
                    a = int(idx[p])
                    m = self.records[i].mean
                    out[t] = (i, a, j) if m[a] >= m[j] else (i, j, a)
                    break
            else:
                raise DatasetError(f"{self.root}: found no two crops of one image whose mean scores differ by >= "
                                   f"{self.margin} in {max_tries} tries; lower the margin")
        return out

    def sample_pairs(self, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
        """n pairs (preferred crop RGB, other crop RGB) of one image, means >= margin apart."""
        return [(self.crop(int(i), int(a)), self.crop(int(i), int(b))) for i, a, b in self.sample_pair_indices(n, rng)]


__all__ = ["DatasetError", "AVADataset", "AVARecord", "CPCDataset", "CPCRecord", "read_rgb", "image_size",
           "read_tags", "read_ava_txt", "parse_cpc_annotation"]
