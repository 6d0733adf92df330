"""The shipped aesthetic weights load and still measure up on freshly generated held-out data."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import autophoto
from autophoto.aesthetics.data import AVADataset
from autophoto.aesthetics.datagen import make_ava_like, read_sidecar
from autophoto.aesthetics.evaluate import AVA_MARGIN, _pairs_by_margin, model_score_fn
from autophoto.aesthetics.losses import exposure
from autophoto.aesthetics.model import load_weights
from autophoto.aesthetics.rater import FURNISHED_SHARE, pair_accuracy, spearman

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


def test_shipped_model_is_the_recipe_and_its_card_meets_the_targets():
    from autophoto.aesthetics.train import RECIPES

    card = json.loads((WEIGHTS / "aesthetic-cpu.json").read_text())
    from autophoto.aesthetics.train import TrainConfig

    recipe, default = dataclasses.asdict(RECIPES["cpu"]["train"]), dataclasses.asdict(TrainConfig())
    added = {k for k in recipe if k not in card["config"]}  # fields added since: the recipe keeps their defaults
    assert {k: recipe[k] for k in added} == {k: default[k] for k in added}
    assert card["config"] == {k: v for k, v in recipe.items() if k not in added}  # the recipe, as is
    t = card["table1"]
    ours, pix = t["ours"], t["pixel statistics"]
    # issue 3's targets on the held-out furnished subset and on the full held-out set
    assert ours["furnished_small_margin_acc"] >= 0.85 and ours["furnished_spearman"] >= 0.85, ours
    assert ours["furnished_small_margin_acc"] - pix["furnished_small_margin_acc"] >= 0.05
    assert ours["furnished_spearman"] - pix["furnished_spearman"] >= 0.08
    assert ours["exposure"] >= 0.95 and ours["min_crop_mse_z"] <= 0.05


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """A small held-out AVA-like set drawn with a seed the shipped card never saw."""
    root = tmp_path_factory.mktemp("fresh") / "ava"
    make_ava_like(root, 160, "apartments/test", seed=12345, size=128, max_scenes=8, progress=False)
    return AVADataset(root), root


@pytest.mark.slow
def test_shipped_model_still_ranks_exposure_and_views(fresh):
    fresh, root = fresh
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
    # furnished views, against the noiseless rater: ~100 views here, so allow 0.08
    side = {r["image_id"]: r for r in read_sidecar(root)}
    rows = [side[r.image_id] for r in fresh.records]
    fm = np.array([r["subject_share"] for r in rows]) >= FURNISHED_SHARE
    rho = spearman(phi[fm], np.array([r["score"] for r in rows])[fm])
    assert fm.sum() >= 60 and rho >= card["furnished_spearman"] - 0.08, (rho, int(fm.sum()))
