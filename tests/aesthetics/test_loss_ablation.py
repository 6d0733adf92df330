"""The aesthetics loss ablation (aesthetics/loss_ablation.py): each variant changes only the loss
weights of eq. 3, the weights reach the loss that is optimised, and a tiny grid trains, measures
Table I per split, resumes without retraining and refuses another configuration."""

from __future__ import annotations

import json

import pytest

from autophoto.aesthetics import loss_ablation as L
from autophoto.constants import AES_LAMBDA, AES_LAMBDA_EXPO, AES_LAMBDA_SIM
from autophoto.errors import RunConfigError, RunExistsError


def test_every_variant_changes_only_its_loss_weights():
    cfg = L.LossAblationConfig()
    full = L.train_config(cfg, "full", quick=False)
    assert (full.lam, full.lam_sim, full.lam_expo) == (AES_LAMBDA, AES_LAMBDA_SIM, AES_LAMBDA_EXPO)
    assert full.iterations == L.LOSS_ABLATION_ITERS and full.seed == 0
    want = {"rank": (1.0, AES_LAMBDA_SIM, AES_LAMBDA_EXPO), "rank+sim": (AES_LAMBDA, AES_LAMBDA_SIM, 0.0),
            "rank+expo": (AES_LAMBDA, 0.0, AES_LAMBDA_EXPO), "full-lam0.3": (0.3, AES_LAMBDA_SIM, AES_LAMBDA_EXPO),
            "full-lam0.9": (0.9, AES_LAMBDA_SIM, AES_LAMBDA_EXPO)}
    for name, weights in want.items():
        t = L.train_config(cfg, name, quick=False)
        assert (t.lam, t.lam_sim, t.lam_expo) == weights, name
        other = {k: v for k, v in vars(t).items() if k not in ("lam", "lam_sim", "lam_expo")}
        assert other == {k: v for k, v in vars(full).items() if k not in ("lam", "lam_sim", "lam_expo")}, name
    with pytest.raises(ValueError, match="unknown loss variant.*rank-only"):
        L.LossAblationConfig(variants=("rank-only",))
    with pytest.raises(ValueError, match="iterations must be an integer"):
        L.LossAblationConfig(iterations=0)
    with pytest.raises(ValueError, match="unknown held-out split"):
        L.LossAblationConfig(splits=("train",))
    from autophoto.aesthetics.train import TrainConfig

    with pytest.raises(ValueError, match="lam_expo must be a number in"):
        TrainConfig(lam_expo=1.5)



def test_the_data_sets_are_the_training_sets_and_the_held_out_sets_of_the_splits(tmp_path, monkeypatch):
    from autophoto.aesthetics import recipe

    calls = []
    monkeypatch.setattr(recipe, "ensure_sets", lambda root, preset, which, quick, progress:
                        calls.append((root, preset, which, quick)) or {k: root / k for k in which})
    cfg = L.LossAblationConfig(iterations=5, variants=("rank",), splits=("val", "lofts"))
    paths = L.data_sets(cfg, tmp_path, progress=False, quick=True)
    assert calls == [(tmp_path, "cpu", ("ava-train", "cpc-train", "ava-val", "cpc-val", "ava-lofts", "cpc-lofts"),
                      True)]
    assert paths["cpc-lofts"] == tmp_path / "cpc-lofts"
    calls.clear()
    assert set(L.data_sets(cfg, tmp_path, held_out=False, progress=False, quick=True)) == {"ava-train", "cpc-train"}
    assert calls == [(tmp_path, "cpu", ("ava-train", "cpc-train"), True)]

@pytest.mark.slow
def test_the_weights_reach_the_optimised_loss(tmp_path):
    """With lambda = 1 the logged loss is the ranking loss alone; with lam_sim = 0 it is
    lam rank + (1 - lam) lam_expo expo (eq. 3), so a variant trains what it says."""
    import numpy as np

    from autophoto.aesthetics.train import TrainConfig, train

    class Pairs:  # a tiny stand-in for the AVA/CPC sets: random images, the first of a pair better
        def __init__(self, seed):
            self.rng = np.random.default_rng(seed)

        def sample_pairs(self, n, rng):
            return [(self.rng.integers(0, 255, (32, 32, 3), dtype=np.uint8),
                     self.rng.integers(0, 255, (32, 32, 3), dtype=np.uint8)) for _ in range(n)]

    for lam, lam_sim, check in ((1.0, AES_LAMBDA_SIM, lambda r: r["loss"] - r["rank"]),
                                (0.6, 0.0, lambda r: r["loss"] - (0.6 * r["rank"] + 0.4 * AES_LAMBDA_EXPO * r["expo"]))):
        cfg = TrainConfig(preset="cpu", iterations=2, batch_pairs=2, warmup=1, log_every=1, lam=lam, lam_sim=lam_sim,
                          checkpoint_every=100)
        res = train(cfg, Pairs(0), Pairs(1), tmp_path / f"l{lam}-{lam_sim}", progress=False)
        assert all(abs(check(r)) < 1e-5 for r in res.log) and res.log[0]["rank"] > 0


@pytest.mark.slow
def test_a_tiny_grid_trains_measures_resumes_and_refuses_another_config(tmp_path):
    cfg = L.LossAblationConfig(iterations=3, variants=("rank", "full"), splits=("val",))
    out, data = tmp_path / "grid", tmp_path / "data"
    res = L.loss_ablation(cfg, out, data_root=data, only=["rank"], progress=False, quick=True, command="test")
    assert set(res["variants"]) == {"rank"} and not (out / "full").exists()
    row = res["variants"]["rank"]
    assert row["loss_weights"]["lam"] == 1.0 and set(row["table1"]) == {"val"}
    assert 0.0 <= row["table1"]["val"]["exposure"] <= 1.0 and row["table1"]["val"]["n_views"] > 0
    stored = json.loads((out / "loss_ablation.json").read_text())
    assert stored["kind"] == "aesthetics-loss-ablation" and stored["config"]["iterations"] == 3
    with pytest.raises(RunExistsError, match="--resume"):
        L.loss_ablation(cfg, out, data_root=data, progress=False, quick=True)
    with pytest.raises(RunConfigError, match="iterations: 3 stored, 4 now"):
        L.loss_ablation(L.LossAblationConfig(iterations=4, variants=("rank", "full"), splits=("val",)), out,
                        data_root=data, resume=True, progress=False, quick=True)
    w = out / "rank" / "aesthetic-cpu.pt"
    stamp = w.stat().st_mtime_ns
    res = L.loss_ablation(cfg, out, data_root=data, resume=True, progress=False, quick=True)
    assert set(res["variants"]) == {"rank", "full"} and w.stat().st_mtime_ns == stamp  # rank not retrained
    assert L.load_loss_ablation(out / "loss_ablation.json")["variants"].keys() == {"rank", "full"}
    md = L.loss_ablation_markdown(res, "val")
    assert "| rank only | full loss (paper) |" in md.splitlines()[0].replace("| metric ", "")
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    with pytest.raises(ValueError, match="not a loss-ablation result"):
        L.load_loss_ablation(bad)


def test_the_table_and_its_picture_follow_the_variants_order():
    import matplotlib

    matplotlib.use("Agg")
    from autophoto.viz.aesthetics import table1_bars

    t = {"cpc_crop_ranking": 0.8, "ava_cross_view": 0.9, "exposure": 0.99, "furnished_small_margin_acc": 0.85,
         "min_crop_mse": 0.01, "min_crop_mse_z": 0.02, "spearman": 0.8, "furnished_spearman": 0.85}
    res = {"variants": {"full": {"label": "full loss (paper)", "table1": {"val": t}},
                        "rank": {"label": "rank only", "table1": {"val": {**t, "exposure": 0.6}}}}}
    table = L.loss_ablation_table(res, "val")
    assert list(table) == ["rank only", "full loss (paper)"]  # LOSS_VARIANTS order, not the file's
    md = L.loss_ablation_markdown(res, "val")
    assert "| exposure ranking accuracy (x4 and x0.5) | 60.0 % | 99.0 % |" in md
    fig = table1_bars(table)
    assert len(fig.axes[0].patches) == 2 * 4  # two variants x four accuracy rows
    with pytest.raises(ValueError, match="no finished variant with a Table I on 'test'"):
        L.loss_ablation_table(res, "test")
    from autophoto.viz.aesthetics import loss_ablation_bars

    fig = loss_ablation_bars({**res, "config": {"splits": ["val"], "iterations": 1500}})
    assert len(fig.axes) == 3 and "1500 iterations" in fig._suptitle.get_text()
    assert [round(b.get_height(), 3) for b in fig.axes[2].patches] == [0.01, 0.01]  # the raw minimal-crop MSE
    with pytest.raises(ValueError, match="no held-out split to draw"):
        loss_ablation_bars(res)


def test_the_effects_table_gives_each_variant_against_rank_only_with_errors():
    t = {"n_views": 1000, "exposure": 0.75, "exposure_over": 0.5, "min_crop_mse": 0.08, "furnished_spearman": 0.80}
    res = {"config": {"splits": ["val", "lofts"]},
           "variants": {"rank": {"label": "rank only", "table1": {"val": t, "lofts": t}},
                        "rank+expo": {"label": "rank + expo", "table1": {
                            "val": {**t, "exposure": 0.95, "exposure_over": 0.9, "min_crop_mse": 0.04},
                            "lofts": {**t, "furnished_spearman": 0.75}}}}}
    md = L.loss_ablation_effects(res)
    head, _, row = md.splitlines()
    assert "cells: val / lofts" in head
    # val: +20 points on 2000 exposure pairs, SE sqrt(.95*.05/2000 + .75*.25/2000) = 1.1 points
    assert row.startswith("| rank + expo | +20.0 ± 1.1 / +0.0 ± 1.4 | +40.0 ± 1.8 / +0.0 ± 2.2 | 0.50 / 1.00 |")
    assert row.endswith("| +0.000 / -0.050 |")
    with pytest.raises(ValueError, match="baseline variant 'full' is not finished"):
        L.loss_ablation_effects(res, baseline="full")


def test_two_processes_of_one_grid_keep_each_others_variants(tmp_path):
    # --only splits a grid across processes: each started from the file as it was, and each
    # writes after every variant; neither may drop what the other finished meanwhile
    path = tmp_path / "loss_ablation.json"
    cfg = L.LossAblationConfig().to_json()
    a = {"kind": L.LOSS_ABLATION_KIND, "config": cfg, "variants": {"rank": {"label": "rank only"}}}
    b = {"kind": L.LOSS_ABLATION_KIND, "config": cfg, "variants": {"full": {"label": "full loss (paper)"}}}
    L._write_merged(path, a)
    got = L._write_merged(path, b)
    assert set(got["variants"]) == set(json.loads(path.read_text())["variants"]) == {"rank", "full"}
    other = {**b, "config": {**cfg, "iterations": 10}, "variants": {"full": {}}}  # another grid: not merged
    assert set(L._write_merged(path, other)["variants"]) == {"full"}
