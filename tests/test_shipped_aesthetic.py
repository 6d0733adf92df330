"""The shipped aesthetic weights load and still measure up on freshly generated held-out data."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import autophoto
from autophoto.aesthetics.data import AVADataset
from autophoto.aesthetics.datagen import make_ava_like
from autophoto.aesthetics.evaluate import AVA_MARGIN, _pairs_by_margin, model_score_fn
from autophoto.aesthetics.losses import exposure
from autophoto.aesthetics.model import load_weights
from autophoto.aesthetics.rater import pair_accuracy

WEIGHTS = Path(autophoto.__file__).parent / "weights"
OURS = WEIGHTS / "aesthetic-cpu.pt"


def test_cards_describe_how_the_weights_were_made():
    for name in ("aesthetic-cpu", "aesthetic-cpu-ven"):
        card = json.loads((WEIGHTS / f"{name}.json").read_text())
        assert card["command"].startswith("autophoto aesthetics train --preset cpu")
        assert card["config"]["seed"] == 0 and card["iterations"] == card["config"]["iterations"]
        assert {"torch", "numpy", "mujoco"} <= set(card["versions"])
        assert {"ours", "VEN-like", "pixel statistics"} <= set(card["table1"])
        assert card["train_wall_s"] > 0
        assert load_weights(WEIGHTS / f"{name}.pt").card["table1"] == card["table1"]


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """A small held-out AVA-like set drawn with a seed the shipped card never saw."""
    root = tmp_path_factory.mktemp("fresh") / "ava"
    make_ava_like(root, 160, "apartments/test", seed=12345, size=128, max_scenes=8, progress=False)
    return AVADataset(root)


def test_shipped_model_still_ranks_exposure_and_views(fresh):
    score = model_score_fn(OURS)
    imgs = [fresh.image(i) for i in range(len(fresh))]
    phi = score(imgs)
    over, under = score([exposure(im, 4.0) for im in imgs]), score([exposure(im, 0.5) for im in imgs])
    expo = float(np.mean(np.concatenate([phi > over, phi > under])))
    pairs = _pairs_by_margin(fresh.means, fresh.genres, AVA_MARGIN, np.random.default_rng(0), 20000)
    cross = pair_accuracy(phi, fresh.means, pairs)
    card = json.loads((WEIGHTS / "aesthetic-cpu.json").read_text())["table1"]["ours"]
    assert expo >= 0.95, expo
    # a small fresh set is noisier than the card's 1500 views: allow 6 points
    assert cross >= card["ava_cross_view"] - 0.06, (cross, card["ava_cross_view"])
    assert len(pairs) > 500
