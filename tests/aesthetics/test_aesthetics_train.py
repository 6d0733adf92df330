"""Training: the paper's loss mix, atomic checkpoints, resume == uninterrupted, cards, Table I plumbing."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch

import autophoto  # noqa: F401
from autophoto._io import sha256_file
from autophoto.aesthetics.data import AVADataset, CPCDataset
from autophoto.aesthetics.datagen import make_ava_like, make_cpc_like
from autophoto.aesthetics.model import load_weights
from autophoto.aesthetics.train import TrainConfig, load_train_checkpoint, lr_at, train


@pytest.fixture(scope="module")
def sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("aes-data")
    make_ava_like(root / "ava", 24, "apartments/train", seed=3, size=64, max_scenes=3, progress=False)
    make_cpc_like(root / "cpc", 4, "apartments/train", seed=3, size=(96, 72), max_scenes=3, progress=False)
    return AVADataset(root / "ava", cache_images=1000), CPCDataset(root / "cpc", cache_images=1000), root


def _cfg(**kw):
    base = dict(preset="cpu", iterations=6, batch_pairs=2, warmup=2, seed=5, checkpoint_every=2, log_every=1,
                threads=1)
    base.update(kw)
    return TrainConfig(**base)


def _state(path):
    return load_weights(path).state_dict()


@pytest.mark.slow
def test_resume_gives_the_same_weights_as_an_uninterrupted_run(sets, tmp_path):
    ava, cpc, _ = sets
    full = train(_cfg(), cpc, ava, tmp_path / "a", progress=False)
    part = train(_cfg(), cpc, ava, tmp_path / "b", progress=False, stop_after=3)
    assert part.iterations == 3 and not part.weights.exists()
    ck = load_train_checkpoint(tmp_path / "b" / "checkpoint.pt")
    assert ck["iteration"] == 3
    # the run layer's config.json and versions.json (autophoto.runs), from the first checkpoint on
    assert json.loads((tmp_path / "b" / "config.json").read_text()) == dataclasses.asdict(_cfg())
    rest = train(_cfg(), cpc, ava, tmp_path / "b", progress=False, resume=True)
    sessions = json.loads((tmp_path / "b" / "versions.json").read_text())["sessions"]
    assert [s["resumed"] for s in sessions] == [False, True]
    assert rest.iterations == 6
    a, b = _state(full.weights), _state(rest.weights)
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert [r["iteration"] for r in rest.log] == list(range(1, 7))
    # no temp files left behind
    assert [p.name for p in (tmp_path / "b").iterdir() if p.name.startswith(".")] == [".autophoto.json"]  # its mark


@pytest.mark.slow
def test_resume_refuses_another_config_and_corrupt_checkpoints(sets, tmp_path):
    ava, cpc, _ = sets
    train(_cfg(), cpc, ava, tmp_path, progress=False, stop_after=2)
    with pytest.raises(ValueError, match="different configuration"):
        train(_cfg(seed=6), cpc, ava, tmp_path, progress=False, resume=True)
    (tmp_path / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="without --resume"):
        train(_cfg(), cpc, ava, tmp_path, progress=False, resume=True)


def test_card_is_complete_and_loads_safely(sets, tmp_path):
    ava, cpc, _ = sets
    r = train(_cfg(iterations=2), cpc, ava, tmp_path, progress=False, card_extra={"command": "x"})
    ck = torch.load(r.weights, map_location="cpu", weights_only=True)
    card = ck["card"]
    assert card["command"] == "x" and card["config"]["seed"] == 5 and card["iterations"] == 2
    assert {"torch", "numpy", "mujoco", "python"} <= set(card["versions"])
    assert json.loads((tmp_path / (r.weights.stem + ".json")).read_text())["mode"] == "full"
    assert (tmp_path / "train_log.csv").read_text().startswith("iteration")
    # the card names the data it was trained on (not an object's repr)
    assert card["data"]["ava"]["format"] == "AVA" and card["data"]["ava"]["images"] == len(ava)
    assert card["data"]["cpc"]["crops"] == sum(len(r.bboxes) for r in cpc.records)
    assert "object at 0x" not in json.dumps(card)


@pytest.mark.slow
def test_loss_mix_sources_and_ven_mode(sets, tmp_path):
    ava, cpc, _ = sets
    calls = {"ava": 0, "cpc": 0}

    class Counting:
        def __init__(self, ds, key):
            self.ds, self.key = ds, key

        def sample_pairs(self, n, rng):
            calls[self.key] += 1
            return self.ds.sample_pairs(n, rng)

    train(_cfg(iterations=40, checkpoint_every=100), Counting(cpc, "cpc"), Counting(ava, "ava"), tmp_path / "f",
          progress=False)
    assert 8 <= calls["cpc"] <= 32 and calls["cpc"] + calls["ava"] == 40  # equal probability (Sec. 6.1)
    calls.update(ava=0, cpc=0)
    r = train(_cfg(iterations=4, mode="ven"), Counting(cpc, "cpc"), None, tmp_path / "v", progress=False)
    assert calls == {"ava": 0, "cpc": 4}
    assert set(r.log[-1]) >= {"loss", "rank"} and "sim" not in r.log[-1]
    with pytest.raises(ValueError, match="needs an AVA-like set"):
        train(_cfg(), cpc, None, tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="mode"):
        _cfg(mode="bogus")


def test_schedule_warms_up_then_decays():
    cfg = _cfg(iterations=100, warmup=10, lr=1e-3)
    lrs = [lr_at(cfg, i) for i in range(100)]
    assert lrs[0] < lrs[9] == pytest.approx(1e-3)
    assert all(a >= b for a, b in zip(lrs[10:], lrs[11:]))
    assert lrs[-1] == pytest.approx(1e-3 * cfg.final_lr_frac, rel=0.05)


@pytest.mark.slow
def test_table1_metrics_respond_to_the_scorer(sets, tmp_path):
    from autophoto.aesthetics.evaluate import format_table, load_heldout, table1

    _, _, root = sets
    held = load_heldout(root / "ava", root / "cpc")
    truth = {id(im): s["score"] for im, s in zip(held.images, held.ava_side)}

    def oracle(images):  # the noiseless score where known, else brightness (exposure copies)
        return np.array([truth.get(id(im), float(im.mean()) / 255.0 - 10.0) for im in images])

    res = table1(oracle, held)
    assert res["spearman"] == pytest.approx(1.0)
    assert res["exposure"] == 1.0  # originals always beat their re-exposed copies
    anti = table1(lambda ims: -oracle(ims), held)
    assert anti["spearman"] == pytest.approx(-1.0)
    table = format_table({"oracle": res, "anti": anti})
    assert "| Spearman with the noiseless rater | 1.000 | -1.000 |" in table
    assert dataclasses.is_dataclass(held)


@pytest.mark.slow
def test_ship_writes_table1_and_notes_into_the_cards(sets, tmp_path, monkeypatch):
    from autophoto.aesthetics import recipe as R

    ava, cpc, _ = sets
    run = tmp_path / "run"
    train(_cfg(iterations=2), cpc, ava, run / "ours", progress=False)
    other = train(_cfg(iterations=2, mode="ven", seed=9), cpc, None, tmp_path / "elsewhere", progress=False)
    seen = {}

    def fake_eval(weights, data_root, **kw):  # Table I itself is tested above; here only the plumbing
        seen.update(weights)
        return {name: {"ava_cross_view": 0.5 + i / 10, "n_views": 3} for i, name in enumerate(list(weights) +
                                                                                            ["pixel statistics"])}

    monkeypatch.setattr(R, "evaluate_weights", fake_eval)
    with pytest.raises(FileNotFoundError, match="finish training first"):
        R.ship(run, data_root=tmp_path / "data", dest=tmp_path / "w")  # no run/ven
    with pytest.raises(ValueError, match="notes are for"):
        R.ship(run, data_root=tmp_path / "data", dest=tmp_path / "w", ven=other.weights, notes={"bogus": "x"})
    res = R.ship(run, data_root=tmp_path / "data", dest=tmp_path / "w", ven=other.weights,
                 notes={"ours": "trained on a shared CPU"})
    assert seen == {"VEN-like": other.weights, "ours": run / "ours" / "aesthetic-cpu.pt"}
    assert set(res) == {"VEN-like", "ours", "pixel statistics"}
    for name, key in (("aesthetic-cpu", "ours"), ("aesthetic-cpu-ven", "VEN-like")):
        card = json.loads((tmp_path / "w" / f"{name}.json").read_text())
        assert card["table1"] == res and "| VEN-like | ours | pixel statistics |" in card["table1_markdown"]
        assert card["heldout"]["split"] == R.TEST_SPLIT
        # the JSON card adds the file's SHA-256 (which the card inside the file cannot hold)
        assert card["sha256"] == sha256_file(tmp_path / "w" / f"{name}.pt")
        assert {**load_weights(tmp_path / "w" / f"{name}.pt").card, "sha256": card["sha256"]} == card
        assert card["mode"] == ("full" if key == "ours" else "ven")
        assert ("notes" in card) == (key == "ours")
    assert (tmp_path / "w" / "aesthetic-cpu-train_log.csv").exists()
    # the shipped files hold the very weights that were trained (fp16 rounding aside)
    a, b = _state(run / "ours" / "aesthetic-cpu.pt"), _state(tmp_path / "w" / "aesthetic-cpu.pt")
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_ship_a_model_under_its_name_with_table1_on_every_split(sets, tmp_path, monkeypatch):
    from autophoto.aesthetics import recipe as R

    ava, cpc, _ = sets
    run = tmp_path / "run"
    train(_cfg(iterations=2), cpc, ava, run / "ours", progress=False)
    calls = []

    def fake_eval(weights, data_root, split="test", **kw):
        calls.append((tuple(weights), split))
        return {name: {"ava_cross_view": {"val": 0.7, "test": 0.8, "lofts": 0.6}[split]} for name in
                list(weights) + ["pixel statistics"]}

    monkeypatch.setattr(R, "evaluate_weights", fake_eval)
    with pytest.raises(ValueError, match="unknown held-out split"):
        R.ship(run, data_root=tmp_path / "d", dest=tmp_path / "w", ven=False, splits=("val", "bogus"))
    with pytest.raises(ValueError, match="must include 'test'"):
        R.ship(run, data_root=tmp_path / "d", dest=tmp_path / "w", ven=False, splits=("val",))
    assert not calls and not (tmp_path / "w").exists()  # refused before any work
    res = R.ship(run, data_root=tmp_path / "d", dest=tmp_path / "w", ven=False, name="aesthetic-mine",
                 splits=("val", "test", "lofts"))
    assert calls == [(("ours",), sp) for sp in ("val", "test", "lofts")]
    assert res["ours"]["ava_cross_view"] == 0.8  # the card's table1 is test's
    assert sorted(p.name for p in (tmp_path / "w").iterdir()) == [
        "aesthetic-mine-train_log.csv", "aesthetic-mine.json", "aesthetic-mine.pt"]
    card = json.loads((tmp_path / "w" / "aesthetic-mine.json").read_text())
    assert card["choices_made_on"] == "apartments/val" and "world" not in card
    assert {sp: t["ours"]["ava_cross_view"] for sp, t in card["table1_by_split"].items()} == {
        "val": 0.7, "test": 0.8, "lofts": 0.6}
    assert card["heldout"]["splits"] == {"val": "apartments/val", "test": "apartments/test", "lofts": "lofts/test"}


@pytest.mark.slow
def test_init_starts_from_saved_weights_and_the_card_says_so(sets, tmp_path):
    from autophoto._io import sha256_file

    ava, cpc, _ = sets
    first = train(_cfg(iterations=2), cpc, ava, tmp_path / "a", progress=False)
    # zero iterations of change: lr 0 keeps the weights where init put them
    cfg = _cfg(iterations=1, lr=0.0, init=str(first.weights))
    second = train(cfg, cpc, ava, tmp_path / "b", progress=False)
    a, b = _state(first.weights), _state(second.weights)
    assert all(torch.equal(a[k], b[k]) for k in a if "running" not in k and "num_batches" not in k)
    card = load_weights(second.weights).card
    assert card["init"]["sha256"] == sha256_file(first.weights) and card["init"]["path"] == str(first.weights)
    fresh = train(_cfg(iterations=1, lr=0.0, seed=6), cpc, ava, tmp_path / "c", progress=False)
    assert not all(torch.equal(a[k], v) for k, v in _state(fresh.weights).items() if k in a)
    with pytest.raises(FileNotFoundError, match="init weights"):
        train(_cfg(init=str(tmp_path / "missing.pt")), cpc, ava, tmp_path / "d", progress=False)
