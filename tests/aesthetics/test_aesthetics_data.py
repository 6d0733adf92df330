"""Tests of the dataset loaders (real AVA and CPC layouts, tiny fixtures built here) and of
the synthetic AVA-like / CPC-like sets (generation, loading back, determinism, splits)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from autophoto.aesthetics.data import AVADataset, CPCDataset, DatasetError, image_size, read_rgb
from autophoto.aesthetics.datagen import (
    ROOM_TAGS,
    TAG_ID,
    crop_boxes,
    make_ava_like,
    make_cpc_like,
    read_sidecar,
)
from autophoto.world import split_seeds


def _jpeg(path: Path, w=16, h=12, value=0):
    path.parent.mkdir(parents=True, exist_ok=True)
    img = np.zeros((h, w, 3), np.uint8)
    img[..., 0] = value  # blue channel in OpenCV's BGR order
    img[: h // 2, :, 2] = 200  # red top half
    assert cv2.imwrite(str(path), img, [cv2.IMWRITE_JPEG_QUALITY, 95])


# ------------------------------------------------------------------------------ AVA fixtures
# (image id, vote counts 1..10, tag 1, tag 2, challenge)
AVA_ROWS = [
    (101, [0, 0, 0, 0, 10, 0, 0, 0, 0, 0], 1, 0, 7),  # mean 5
    (102, [0, 0, 0, 0, 0, 0, 0, 10, 0, 0], 1, 2, 7),  # mean 8
    (103, [0, 0, 5, 0, 0, 0, 0, 0, 0, 5], 1, 0, 7),  # mean 6.5
    (104, [10, 0, 0, 0, 0, 0, 0, 0, 0, 0], 2, 0, 8),  # mean 1
    (105, [0, 0, 0, 0, 0, 0, 0, 0, 0, 4], 2, 0, 8),  # mean 10
    (106, [1, 1, 1, 1, 1, 1, 1, 1, 1, 1], 3, 0, 9),  # mean 5.5, alone in its genre
]
TAGS = "1 Abstract\n2 Black and White\n3 Landscape\n"


def _ava_line(k, row):
    iid, counts, t1, t2, ch = row
    return " ".join(str(v) for v in (k, iid, *counts, t1, t2, ch))


def _make_ava(root: Path, rows=AVA_ROWS, tags=TAGS, lines=None):
    root.mkdir(parents=True, exist_ok=True)
    (root / "tags.txt").write_text(tags)
    text = "\n".join(lines if lines is not None else [_ava_line(k + 1, r) for k, r in enumerate(rows)]) + "\n"
    (root / "AVA.txt").write_text(text)
    for k, r in enumerate(rows):
        _jpeg(root / "images" / f"{r[0]}.jpg", value=10 * k)
    return root


def test_ava_parsing_and_means(tmp_path):
    ds = AVADataset(_make_ava(tmp_path / "ava"), margin=1.0)
    assert len(ds) == 6
    assert ds.tags == {1: "Abstract", 2: "Black and White", 3: "Landscape"}
    np.testing.assert_allclose(ds.means, [5, 8, 6.5, 1, 10, 5.5])
    assert list(ds.genres) == [1, 1, 1, 2, 2, 3]
    r = ds[1]
    assert (r.image_id, r.tag1, r.tag2, r.challenge, r.n_votes, r.line) == (102, 1, 2, 7, 10, 2)
    img = ds.image(0)
    assert img.dtype == np.uint8 and img.shape == (12, 16, 3)
    assert img[0, 0, 0] > 150 and img[-1, -1, 0] < 50  # RGB order: red on top
    assert ds.genre_name(2) == "Black and White" and ds.genre_name(0) == "(none)"


def test_ava_pairs_respect_genre_and_margin(tmp_path):
    ds = AVADataset(_make_ava(tmp_path / "ava"), margin=2.0)
    rng = np.random.default_rng(0)
    idx = ds.sample_pair_indices(300, rng)
    assert idx.shape == (300, 2)
    for i, j in idx:
        assert ds.genres[i] == ds.genres[j] != 3
        assert ds.means[i] - ds.means[j] >= 2.0
    assert {tuple(p) for p in idx.tolist()} == {(1, 0), (4, 3)}  # 8 vs 5 and 10 vs 1 (8 vs 6.5 is < 2 apart)
    pairs = ds.sample_pairs(4, np.random.default_rng(1))
    assert len(pairs) == 4 and all(a.shape == (12, 16, 3) and b.dtype == np.uint8 for a, b in pairs)
    assert np.array_equal(ds.sample_pair_indices(20, np.random.default_rng(5)),
                          ds.sample_pair_indices(20, np.random.default_rng(5)))
    with pytest.raises(DatasetError, match="lower the margin"):
        AVADataset(tmp_path / "ava", margin=20).sample_pair_indices(1, rng)


def test_ava_pairs_margin_and_untagged(tmp_path):
    rows = [(1, [0, 0, 0, 0, 10, 0, 0, 0, 0, 0], 0, 0, 1), (2, [0, 0, 0, 0, 0, 0, 0, 10, 0, 0], 0, 0, 1)]
    root = _make_ava(tmp_path / "u", rows=rows)
    assert AVADataset(root, margin=1.0).sample_pair_indices(3, np.random.default_rng(0)).tolist() == [[1, 0]] * 3
    with pytest.raises(DatasetError, match="no genre"):
        AVADataset(root, margin=1.0, pair_untagged=False).sample_pair_indices(1, np.random.default_rng(0))


def test_ava_image_cache(tmp_path):
    ds = AVADataset(_make_ava(tmp_path / "ava"), cache_images=2)
    a = ds.image(0)
    assert ds.image(0) is a
    ds.image(1), ds.image(2)
    assert ds.image(0) is not a and np.array_equal(ds.image(0), a)


@pytest.mark.parametrize("bad, match", [
    ("1 101 0 0 0 0 10 0 0 0 0 0 1 0", r"AVA.txt:2: expected 15 integers.*got 14"),
    ("1 101 0 0 0 0 x 0 0 0 0 0 1 0 7", r"AVA.txt:2: column 7 \(votes for 5\) is not an integer"),
    ("1 101 0 0 0 0 0 0 0 0 0 0 1 0 7", r"AVA.txt:2: image 101 has zero votes"),
    ("1 101 0 0 0 0 -3 0 0 0 0 5 1 0 7", r"AVA.txt:2: negative vote count"),
    ("1 102 0 0 0 0 10 0 0 0 0 0 1 0 7", r"AVA.txt:2: image id 102 already listed on line 1"),
    ("1 101 0 0 0 0 10 0 0 0 0 0 99 0 7", r"AVA.txt:2: semantic tag 99 \(column 13\) is not in"),
    ("1 101 0 0 0 0 10 0 0 0 0 0 1 42 7", r"AVA.txt:2: semantic tag 42 \(column 14\)"),
])
def test_ava_malformed_lines(tmp_path, bad, match):
    rows = AVA_ROWS[1:3]
    root = _make_ava(tmp_path / "ava", rows=rows + [AVA_ROWS[0]], lines=[_ava_line(1, rows[0]), bad])
    with pytest.raises(DatasetError, match=match):
        AVADataset(root)


def test_ava_missing_files(tmp_path):
    root = _make_ava(tmp_path / "ava")
    (root / "images" / "104.jpg").unlink()
    with pytest.raises(DatasetError, match=r"1 of 6 images listed in AVA.txt are missing \(e.g. 104.jpg; first on "
                                           r"line 4\).*missing='skip'"):
        AVADataset(root)
    ds = AVADataset(root, missing="skip")
    assert len(ds) == 5 and ds.skipped == [104]
    (root / "images" / "105.jpg").write_bytes(b"not a jpeg")
    with pytest.raises(DatasetError, match="105.jpg: not a readable image"):
        AVADataset(root, missing="skip").image(3)
    with pytest.raises(DatasetError, match="tags file not found"):
        (root / "tags.txt").unlink()
        AVADataset(root)
    with pytest.raises(DatasetError, match="AVA root directory not found"):
        AVADataset(tmp_path / "nope")


@pytest.mark.parametrize("tags, match", [
    ("1 Abstract\nx Bad\n", r"tags.txt:2: expected 'id name' with an integer id"),
    ("1 Abstract\n2\n", r"tags.txt:2: tag 2 has no name"),
    ("1 Abstract\n1 Again\n", r"tags.txt:2: tag id 1 is defined twice"),
])
def test_ava_bad_tags(tmp_path, tags, match):
    with pytest.raises(DatasetError, match=match):
        AVADataset(_make_ava(tmp_path / "ava", tags=tags))


def test_dataset_error_is_value_error():
    assert issubclass(DatasetError, ValueError)


# ------------------------------------------------------------------------------ CPC fixtures
def _cpc_ann(scores, boxes, twice=True):
    s = json.dumps({"scores": scores, "bboxes": boxes})
    return json.dumps(s) if twice else s


BOXES = [[0, 0, 16, 12], [0, 0, 8, 6], [4, 2, 16, 12], [2, 2, 10, 10]]
SCORES = [[5, 1, 3, 2], [4, 2, 3, 3], [5, 1, 4, 2]]  # means 4.67, 1.33, 3.33, 2.33


def _make_cpc(root: Path, anns: dict | None = None):
    anns = anns if anns is not None else {"a.jpg": _cpc_ann(SCORES, BOXES), "b.jpg": _cpc_ann(SCORES[:1], BOXES)}
    (root / "CollectedAnnotationsRaw").mkdir(parents=True, exist_ok=True)
    for name, text in anns.items():
        _jpeg(root / "images" / name)
        (root / "CollectedAnnotationsRaw" / f"{name}.txt").write_text(text)
    return root


def test_cpc_parsing_means_and_pairs(tmp_path):
    ds = CPCDataset(_make_cpc(tmp_path / "cpc"), margin=1.0)
    assert len(ds) == 2 and [r.name for r in ds.records] == ["a.jpg", "b.jpg"]
    r = ds[0]
    assert r.size == (16, 12) and r.scores.shape == (3, 4) and r.bboxes.tolist() == BOXES
    np.testing.assert_allclose(r.mean, [14 / 3, 4 / 3, 10 / 3, 7 / 3])
    assert ds.score_range == (1.0, 5.0)
    assert ds.crop(0, 1).shape == (6, 8, 3) and ds.crop(0, 3).shape == (8, 8, 3)
    rng = np.random.default_rng(0)
    for i, a, b in ds.sample_pair_indices(200, rng):
        m = ds[i].mean
        assert m[a] - m[b] >= 1.0
    pairs = ds.sample_pairs(5, rng)
    assert len(pairs) == 5 and all(p.dtype == np.uint8 and p.ndim == 3 for pair in pairs for p in pair)
    # a file holding the JSON object directly is accepted too
    ds1 = CPCDataset(_make_cpc(tmp_path / "once", {"c.jpg": _cpc_ann(SCORES, BOXES, twice=False)}))
    np.testing.assert_allclose(ds1[0].mean, r.mean)
    with pytest.raises(DatasetError, match="lower the margin"):
        CPCDataset(tmp_path / "cpc", margin=10).sample_pair_indices(1, rng)


@pytest.mark.parametrize("text, match", [
    ('"{\\"scores\\": [[1, 2]', r"a.jpg.txt:1: bad JSON"),
    ('"{scores: 1}"', r"a.jpg.txt:1: the JSON string does not hold valid JSON"),
    (json.dumps(json.dumps({"scores": SCORES})), r"expected an object with 'scores' and 'bboxes'"),
    (_cpc_ann(SCORES, [[0, 0, 17, 12]] + BOXES[1:]), r"bbox 0 \[0, 0, 17, 12\] is outside the 16x12 image"),
    (_cpc_ann(SCORES, [[5, 0, 5, 12]] + BOXES[1:]), r"bbox 0 .* or empty"),
    (_cpc_ann(SCORES, [[0, 0, 16]] + BOXES[1:]), r"bbox 0 must be 4 numbers"),
    (_cpc_ann([[1, 2, 3, 4], [1, 2, 3]], BOXES), r"annotator 1 has 3 scores; expected one per bbox \(4\)"),
    (_cpc_ann([[1, 2, "x", 4]], BOXES), r"annotator 0, crop 2: score 'x' is not a number"),
    (_cpc_ann([], BOXES), r"'scores' must be a non-empty list"),
])
def test_cpc_malformed_annotations(tmp_path, text, match):
    with pytest.raises(DatasetError, match=match):
        CPCDataset(_make_cpc(tmp_path / "cpc", {"a.jpg": text}))


def test_cpc_missing_and_crop_count(tmp_path):
    root = _make_cpc(tmp_path / "cpc")
    with pytest.raises(DatasetError, match="4 bboxes, expected 24"):
        CPCDataset(root, n_crops=24)
    (root / "images" / "b.jpg").unlink()
    with pytest.raises(DatasetError, match=r"b.jpg.txt: its image .*b.jpg is missing"):
        CPCDataset(root)
    assert len(CPCDataset(root, missing="skip")) == 1
    with pytest.raises(DatasetError, match="directory not found"):
        CPCDataset(tmp_path / "empty")
    # a box one pixel outside is accepted with bbox_slack=1 (and clipped)
    root2 = _make_cpc(tmp_path / "slack", {"a.jpg": _cpc_ann(SCORES, [[-1, 0, 17, 12]] + BOXES[1:])})
    assert CPCDataset(root2, bbox_slack=1)[0].bboxes[0].tolist() == [0, 0, 16, 12]


def test_image_size_from_headers(tmp_path):
    _jpeg(tmp_path / "x.jpg", w=37, h=23)
    assert image_size(tmp_path / "x.jpg") == (37, 23)
    cv2.imwrite(str(tmp_path / "y.png"), np.zeros((9, 14, 3), np.uint8))
    assert image_size(tmp_path / "y.png") == (14, 9)
    assert read_rgb(tmp_path / "y.png").shape == (9, 14, 3)
    with pytest.raises(DatasetError, match="not found"):
        read_rgb(tmp_path / "z.jpg")


# ------------------------------------------------------------------------------ synthetic sets
def _files(root: Path) -> dict[str, bytes]:
    """A set's files and their bytes (less its mark, which says when and by whom it was made)."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and p.name != ".autophoto.json"}


@pytest.fixture(scope="module")
def ava_like(tmp_path_factory):
    root = tmp_path_factory.mktemp("syn")
    make_ava_like(root / "a", 12, "apartments/train", seed=0, size=48, max_scenes=3, progress=False)
    return root


@pytest.mark.slow
def test_ava_like_loads_back(ava_like):
    root = ava_like / "a"
    ds = AVADataset(root, margin=0.3)
    side = read_sidecar(root)
    assert len(ds) == len(side) == 12
    meta = json.loads((root / "meta.json").read_text())
    family, seeds = split_seeds("apartments/train")
    assert meta["split"] == "apartments/train" and set(meta["scene_seeds"]) <= set(seeds)
    assert len(meta["scene_seeds"]) == 3
    assert set(ds.tags.values()) == set(ROOM_TAGS) and ds.tags == {v: k for k, v in TAG_ID.items()}
    for r, s in zip(ds.records, side):
        assert s["image_id"] == r.image_id and r.challenge == s["scene_seed"] in meta["scene_seeds"]
        assert ds.tags[r.tag1] == s["room_kind"] and r.tag2 == 0
        assert 20 <= r.n_votes <= 1000 and s["n_votes"] == r.n_votes
        assert abs(r.mean - s["mean_vote"]) < 1e-5 and 1 <= s["score"] <= 10
        assert set(s["terms"]) >= {"truncation", "rule_of_thirds", "exposure"} and s["family"] == family
        assert ds.image(0).shape == (48, 48, 3)
    kinds = {s["room_kind"] for s in side}
    assert kinds <= {"living", "bedroom", "kitchen", "office", "hallway"}
    votes = np.array([r.n_votes for r in ds.records])
    assert 100 < votes.mean() < 350 and votes.std() > 0  # about 200 votes an image, varied
    means, scores = ds.means, np.array([s["score"] for s in side])
    assert np.corrcoef(means, scores)[0, 1] > 0.8


@pytest.mark.slow
def test_ava_like_deterministic_and_idempotent(ava_like, tmp_path):
    b = tmp_path / "b"
    res = make_ava_like(b, 12, "apartments/train", seed=0, size=48, max_scenes=3, progress=False)
    assert not res["skipped"] and res["views_per_s"] > 0
    assert _files(ava_like / "a") == _files(b)
    assert make_ava_like(b, 12, "apartments/train", seed=0, size=48, max_scenes=3, progress=False)["skipped"]
    with pytest.raises(FileExistsError, match="overwrite"):
        make_ava_like(b, 12, "apartments/train", seed=1, size=48, max_scenes=3, progress=False)
    make_ava_like(b, 5, "apartments/train", seed=1, size=32, max_scenes=1, overwrite=True, progress=False)
    assert len(AVADataset(b)) == 5 and not list(tmp_path.glob(".b.*"))  # no temporary leftovers


@pytest.mark.slow
def test_ava_like_heldout_uses_test_scenes(tmp_path):
    make_ava_like(tmp_path / "t", 6, "apartments/test", seed=1, size=32, max_scenes=2, progress=False)
    ds = AVADataset(tmp_path / "t")
    _, test_seeds = split_seeds("apartments/test")
    _, train_seeds = split_seeds("apartments/train")
    assert {r.challenge for r in ds.records} <= set(test_seeds)
    assert not {s["scene_seed"] for s in read_sidecar(tmp_path / "t")} & set(train_seeds)
    with pytest.raises(ValueError, match="unknown split 'apartments/holdout'; known splits"):
        make_ava_like(tmp_path / "v", 6, "apartments/holdout", progress=False)
    assert not (tmp_path / "v").exists()


@pytest.mark.slow
def test_cpc_like_loads_back_and_is_deterministic(tmp_path):
    kw = dict(split="apartments/test", seed=3, size=(96, 72), max_scenes=2, progress=False)
    make_cpc_like(tmp_path / "c1", 4, **kw)
    make_cpc_like(tmp_path / "c2", 4, **kw)
    ann1 = _files(tmp_path / "c1" / "CollectedAnnotationsRaw")
    assert ann1 == _files(tmp_path / "c2" / "CollectedAnnotationsRaw") and len(ann1) == 4
    assert _files(tmp_path / "c1") == _files(tmp_path / "c2")
    ds = CPCDataset(tmp_path / "c1", n_crops=24, margin=0.5)
    side = read_sidecar(tmp_path / "c1")
    assert len(ds) == 4 and ds.score_range[0] >= 1 and ds.score_range[1] <= 5
    _, test_seeds = split_seeds("apartments/test")
    for r, s in zip(ds.records, side):
        assert r.size == (96, 72) and r.scores.shape == (6, 24) and s["name"] == r.name
        assert np.all(r.scores == np.round(r.scores)) and s["scene_seed"] in test_seeds
        assert [c["bbox"] for c in s["crops"]] == r.bboxes.tolist()
        assert all(1 <= c["score"] <= 10 for c in s["crops"])
        # the noiseless crop scores and the annotators' means agree in rank
        m = np.array([c["score"] for c in s["crops"]])
        assert np.corrcoef(m, r.mean)[0, 1] > 0.3
    i, a, b = ds.sample_pair_indices(1, np.random.default_rng(0))[0]
    x1, y1, x2, y2 = ds[i].bboxes[a]
    assert ds.crop(i, a).shape == (y2 - y1, x2 - x1, 3)
    text = (tmp_path / "c1" / "CollectedAnnotationsRaw" / "000001.jpg.txt").read_text()
    assert isinstance(json.loads(text), str) and set(json.loads(json.loads(text))) == {"scores", "bboxes"}


def test_crop_boxes():
    rng = np.random.default_rng(0)
    boxes = crop_boxes(192, 144, 24, rng)
    assert len(boxes) == 24
    for k, (x1, y1, x2, y2) in enumerate(boxes):
        assert 0 <= x1 < x2 <= 192 and 0 <= y1 < y2 <= 144
        if k < 3:
            assert (x2 - x1) >= 0.89 * 192 and (y2 - y1) >= 0.89 * 144
    scale = np.array([np.sqrt((b[2] - b[0]) * (b[3] - b[1]) / (192 * 144)) for b in boxes[3:]])
    assert scale.min() >= 0.3 and scale.max() <= 0.96 and scale.std() > 0.05
    assert len({round((b[2] - b[0]) / (b[3] - b[1]), 1) for b in boxes}) >= 3  # varied aspect ratios


@pytest.mark.slow
def test_cli_data(tmp_path, capsys):
    from autophoto.cli import main

    assert main(["data", "ava-like", "--out", str(tmp_path / "a"), "--n", "3", "--max-scenes", "1", "--size", "32",
                 "--quiet"]) == 0
    assert len(AVADataset(tmp_path / "a")) == 3
    assert main(["data", "cpc-like", "--out", str(tmp_path / "c"), "--n", "2", "--max-scenes", "1", "--width", "64",
                 "--height", "48", "--quiet", "--split", "apartments/test"]) == 0
    assert len(CPCDataset(tmp_path / "c")) == 2
    assert main(["data", "ava-like", "--out", str(tmp_path / "x"), "--n", "3", "--split", "nope", "--quiet"]) == 2
    assert "unknown split 'nope'" in capsys.readouterr().err
    assert main(["data", "ava-like", "--out", str(tmp_path / "a"), "--n", "4", "--quiet"]) == 2
