"""The world-2 aesthetic model (issue 13): its card, and its Table I re-measured on fresh views of
the validation split (where its recipe was chosen) and of the unseen lofts."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import autophoto
from autophoto.aesthetics.data import AVADataset
from autophoto.aesthetics.datagen import make_ava_like, read_sidecar
from autophoto.aesthetics.evaluate import model_score_fn
from autophoto.aesthetics.losses import exposure
from autophoto.aesthetics.model import load_weights
from autophoto.aesthetics.rater import FURNISHED_SHARE, spearman

WEIGHTS = Path(autophoto.__file__).parent / "weights"
W2 = WEIGHTS / "aesthetic-cpu-w2.pt"
CARD = json.loads((WEIGHTS / "aesthetic-cpu-w2.json").read_text())


def test_card_says_where_it_was_made_and_chosen():
    from autophoto.aesthetics.train import RECIPES

    assert CARD["world"] == 2 and CARD["choices_made_on"] == "apartments/val"
    # the cpu recipe's batch, losses and data, fine-tuned from the shipped world-1 model (see its notes)
    cmd = CARD["command"]
    assert cmd.startswith("autophoto aesthetics train --preset cpu") and "--world 2" in cmd
    assert "--init autophoto/weights/aesthetic-cpu.pt" in cmd and "--iterations 1500" in cmd
    cfg, base = CARD["config"], dataclasses.asdict(RECIPES["cpu"]["train"])
    from autophoto.aesthetics.train import TrainConfig

    added = {k for k in base if k not in cfg}  # fields added since: the recipe keeps their defaults
    assert {k: base[k] for k in added} == {k: getattr(TrainConfig(), k) for k in added}
    assert {k: v for k, v in cfg.items() if k not in ("iterations", "lr", "warmup", "init")} == {
        k: v for k, v in base.items() if k not in ("iterations", "lr", "warmup", "init") and k not in added}
    assert cfg["iterations"] == CARD["iterations"] == 1500
    assert CARD["init"]["path"] == cfg["init"] == "autophoto/weights/aesthetic-cpu.pt"
    from autophoto._io import sha256_file

    assert CARD["init"]["sha256"] == sha256_file(WEIGHTS / "aesthetic-cpu.pt")  # the very model it started from
    assert CARD["world"] == 2 and load_weights(W2).card["world"] == 2
    assert set(CARD["table1_by_split"]) == {"val", "test", "lofts"}
    assert CARD["table1_by_split"]["test"] == CARD["table1"]
    assert load_weights(W2).card["table1_by_split"] == CARD["table1_by_split"]


def _fresh(tmp_path_factory, split):
    root = tmp_path_factory.mktemp(split.replace("/", "-")) / "ava"
    make_ava_like(root, 160, split, seed=12345, size=128, max_scenes=8, progress=False, world=2)
    return AVADataset(root), root


@pytest.mark.slow
@pytest.mark.parametrize("split, key", [("apartments/val", "val"), ("lofts/test", "lofts")])
def test_world2_model_holds_on_fresh_views(tmp_path_factory, split, key):
    ds, root = _fresh(tmp_path_factory, split)
    score = model_score_fn(W2)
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


@pytest.mark.slow
def test_world2_ven_like_holds_on_fresh_val_views_and_ours_beats_it_on_exposure(tmp_path_factory):
    """The world-2 VEN-like model re-measured on fresh val sets (another seed): its crop ranking as
    its card says, and the gap that the robustness losses buy (exposure) still there."""
    from autophoto.aesthetics.datagen import make_cpc_like
    from autophoto.aesthetics.evaluate import load_heldout, table1

    ven_w = WEIGHTS / "aesthetic-cpu-w2-ven.pt"
    ven_card = json.loads(ven_w.with_suffix(".json").read_text())
    assert ven_card["world"] == 2 and ven_card["config"]["mode"] == "ven"
    assert "--init autophoto/weights/aesthetic-cpu-ven.pt" in ven_card["command"]
    root = tmp_path_factory.mktemp("ven-val")
    make_ava_like(root / "ava", 160, "apartments/val", seed=12345, size=128, max_scenes=8, progress=False, world=2)
    make_cpc_like(root / "cpc", 12, "apartments/val", seed=12345, max_scenes=8, progress=False, world=2)
    held = load_heldout(root / "ava", root / "cpc")
    ven, ours = table1(model_score_fn(ven_w), held), table1(model_score_fn(W2), held)
    want = ven_card["table1_by_split"]["val"]["VEN-like"]
    # 12 wide images here against the card's 120: allow 8 points
    assert ven["cpc_crop_ranking"] >= want["cpc_crop_ranking"] - 0.08, (ven["cpc_crop_ranking"], want)
    assert ours["exposure"] - ven["exposure"] >= 0.08, (ours["exposure"], ven["exposure"])
