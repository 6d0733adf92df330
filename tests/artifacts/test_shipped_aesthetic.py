"""The shipped aesthetic models: their cards say how they were made (the pretrained models
fine-tuned, the recipe chosen on apartments/val), and their Table I re-measured on fresh views of
the validation split, the test split and the unseen lofts."""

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
from autophoto.paths import RETIRED_AT

WEIGHTS = Path(autophoto.__file__).parent / "weights"
OURS = WEIGHTS / "aesthetic-cpu.pt"
VEN = WEIGHTS / "aesthetic-cpu-ven.pt"
CARD = json.loads(OURS.with_suffix(".json").read_text())


@pytest.mark.parametrize("path", [OURS, VEN], ids=["ours", "ven"])
def test_cards_describe_how_the_weights_were_made(path):
    from autophoto.aesthetics.train import RECIPES, TrainConfig

    card = json.loads(path.with_suffix(".json").read_text())
    cmd, cfg = card["command"], card["config"]
    assert cmd.startswith("autophoto aesthetics train --preset cpu") and "world" not in cmd
    assert "--iterations 1500" in cmd and "--init runs/reproduce/pretrain/" in cmd
    assert cfg["seed"] == 0 and card["iterations"] == cfg["iterations"] == 1500
    assert cfg["mode"] == ("full" if path == OURS else "ven")
    # the cpu recipe's batch, losses and data, fine-tuned from the pretrained model
    base = dataclasses.asdict(RECIPES["cpu"]["train"])
    added = {k for k in base if k not in cfg}  # fields added since: the recipe keeps their defaults
    assert {k: base[k] for k in added} == {k: getattr(TrainConfig(), k) for k in added}
    skip = ("iterations", "lr", "warmup", "init", "mode")
    assert {k: v for k, v in cfg.items() if k not in skip} == {k: v for k, v in base.items()
                                                               if k not in skip and k not in added}
    init = card["init"]  # the pretrained model it started from: the last commit that ships it, its hash
    assert init["commit"].startswith(RETIRED_AT) and init["made_in_world"] == 1 and len(init["sha256"]) == 64
    assert init["iterations"] == 4500 and init["remade_by"].startswith("autophoto reproduce --only ")
    assert card["made_in_world"] == 2 and card["choices_made_on"] == "apartments/val"
    assert {"torch", "numpy", "mujoco"} <= set(card["versions"])
    assert {"ours", "VEN-like", "pixel statistics"} <= set(card["table1"])
    assert set(card["table1_by_split"]) == {"val", "test", "lofts"}
    assert card["table1_by_split"]["test"] == card["table1"] and card["train_wall_s"] > 0
    assert load_weights(path).card["table1_by_split"] == card["table1_by_split"]


def test_its_card_meets_the_targets():
    t = CARD["table1"]
    ours, pix = t["ours"], t["pixel statistics"]
    assert ours["furnished_small_margin_acc"] >= 0.85 and ours["furnished_spearman"] >= 0.85, ours
    assert ours["furnished_small_margin_acc"] > pix["furnished_small_margin_acc"]
    assert ours["exposure"] >= 0.95 and ours["exposure"] - pix["exposure"] >= 0.1
    assert ours["min_crop_mse_z"] <= 0.05


def _fresh(tmp_path_factory, split):
    """A small held-out AVA-like set drawn with a seed the shipped card never saw."""
    root = tmp_path_factory.mktemp(split.replace("/", "-")) / "ava"
    make_ava_like(root, 160, split, seed=12345, size=128, max_scenes=8, progress=False)
    return AVADataset(root), root


@pytest.mark.slow
@pytest.mark.parametrize("split, key", [("apartments/val", "val"), ("apartments/test", "test"),
                                        ("lofts/test", "lofts")])
def test_it_holds_on_fresh_views(tmp_path_factory, split, key):
    ds, root = _fresh(tmp_path_factory, split)
    score = model_score_fn(OURS)
    imgs = [ds.image(i) for i in range(len(ds))]
    phi = score(imgs)
    over, under = score([exposure(im, 4.0) for im in imgs]), score([exposure(im, 0.5) for im in imgs])
    expo = float(np.mean(np.concatenate([phi > over, phi > under])))
    card = CARD["table1_by_split"][key]["ours"]
    assert expo >= card["exposure"] - 0.04, (expo, card["exposure"])
    side = {r["image_id"]: r for r in read_sidecar(root)}
    rows = [side[r.image_id] for r in ds.records]
    fm = np.array([r["subject_share"] for r in rows]) >= FURNISHED_SHARE
    rho = spearman(phi[fm], np.array([r["score"] for r in rows])[fm])
    # ~100 furnished views here against the card's ~900: allow 0.1
    assert fm.sum() >= 50 and rho >= card["furnished_spearman"] - 0.1, (rho, int(fm.sum()), card["furnished_spearman"])
    if key == "test":  # cross-view ranking: a small fresh set is noisier than the card's 1500 views
        pairs = _pairs_by_margin(ds.means, ds.genres, AVA_MARGIN, np.random.default_rng(0), 20000)
        cross = pair_accuracy(phi, ds.means, pairs)
        assert len(pairs) > 500 and cross >= card["ava_cross_view"] - 0.06, (cross, card["ava_cross_view"])


@pytest.mark.slow
def test_the_ven_like_model_holds_on_fresh_val_views_and_ours_beats_it_on_exposure(tmp_path_factory):
    """The VEN-like model re-measured on fresh val sets (another seed): its crop ranking as its card
    says, and the gap that the robustness losses buy (exposure) still there."""
    from autophoto.aesthetics.datagen import make_cpc_like
    from autophoto.aesthetics.evaluate import load_heldout, table1

    ven_card = json.loads(VEN.with_suffix(".json").read_text())
    root = tmp_path_factory.mktemp("ven-val")
    make_ava_like(root / "ava", 160, "apartments/val", seed=12345, size=128, max_scenes=8, progress=False)
    make_cpc_like(root / "cpc", 12, "apartments/val", seed=12345, max_scenes=8, progress=False)
    held = load_heldout(root / "ava", root / "cpc")
    ven, ours = table1(model_score_fn(VEN), held), table1(model_score_fn(OURS), held)
    want = ven_card["table1_by_split"]["val"]["VEN-like"]
    # 12 wide images here against the card's 120: allow 8 points
    assert ven["cpc_crop_ranking"] >= want["cpc_crop_ranking"] - 0.08, (ven["cpc_crop_ranking"], want)
    assert ours["exposure"] - ven["exposure"] >= 0.08, (ours["exposure"], ven["exposure"])
