"""The shipped aesthetics loss ablation (weights/loss-ablation.gz): results only, no weights (the
issue's choice), so nothing can be re-measured without six trainings. What can be checked is
checked: the card is verified before the file is read; the grid is the one the code defines
(variants, loss weights, budget, seed, splits); every row is a complete Table I on
held-out sets of the stated sizes; the card's numbers, the results page's tables
(docs/results/loss-ablation.md) and its figure are those of the file, not hand-copied ones."""

from __future__ import annotations

from pathlib import Path

import pytest

from autophoto._io import ArtifactError
from autophoto.aesthetics import loss_ablation as L
from autophoto.cards import read_card, verify_artifact

ROOT = Path(__file__).resolve().parents[2]
RES = L.load_loss_ablation()
TABLE1_KEYS = {"cpc_crop_ranking", "ava_cross_view", "exposure", "exposure_over", "exposure_under", "min_crop_mse",
               "min_crop_mse_z", "spearman", "furnished_spearman", "furnished_small_margin_acc"}


def test_it_is_the_grid_the_code_defines():
    assert RES is not None and RES["kind"] == L.LOSS_ABLATION_KIND and RES["quick"] is False
    assert RES["config"] == L.LossAblationConfig().to_json()
    assert RES["config"]["iterations"] == L.LOSS_ABLATION_ITERS
    assert list(RES["variants"]) and set(RES["variants"]) == set(L.LOSS_VARIANTS)
    for name, row in RES["variants"].items():
        v = L.LOSS_VARIANTS[name]
        assert row["loss_weights"] == {"lam": v.lam, "lam_sim": v.lam_sim, "lam_expo": v.lam_expo}, name
        assert row["label"] == v.label and len(row["weights_sha256"]) == 64, name
        assert row["learning_curve"][-1]["iteration"] == L.LOSS_ABLATION_ITERS, name  # trained to the budget
        for sp in L.LOSS_ABLATION_SPLITS:
            t = row["table1"][sp]
            assert TABLE1_KEYS <= set(t) and t["n_views"] == 1500 and t["cpc_pairs"] > 10_000, (name, sp)
            # the exposure row is the mean of its two halves (x4 and x0.5 copies of the same views)
            assert t["exposure"] == pytest.approx((t["exposure_over"] + t["exposure_under"]) / 2), (name, sp)
    weights = [r["weights_sha256"] for r in RES["variants"].values()]
    assert len(set(weights)) == len(weights)  # six different models


def test_the_card_is_checked_first_and_holds_the_files_numbers(tmp_path):
    card = read_card(L.SHIPPED_LOSS_ABLATION)
    assert card.kind == "loss-ablation"
    assert card.command.startswith("autophoto aesthetics ablate-loss") and "world" not in card.command
    assert card.data["missing"] == [] and card.seed == 0
    for name, row in RES["variants"].items():
        assert card.metrics["table1"][name] == row["table1"], name
    for sp in L.LOSS_ABLATION_SPLITS:
        assert card.metrics["markdown"][sp] == L.loss_ablation_markdown(RES, sp)
    assert card.metrics["effects_markdown"] == L.loss_ablation_effects(RES)
    from conftest import corrupted_copy

    copy = corrupted_copy(L.SHIPPED_LOSS_ABLATION, tmp_path)
    with pytest.raises(ArtifactError, match="does not match its card"):
        verify_artifact(copy, required=True)


def test_the_results_page_gives_the_files_tables_the_command_and_the_figure():
    section = (ROOT / "docs" / "results" / "loss-ablation.md").read_text(encoding="utf-8")
    assert read_card(L.SHIPPED_LOSS_ABLATION).command in section
    for sp in L.LOSS_ABLATION_SPLITS:
        assert L.loss_ablation_markdown(RES, sp) in section, sp
    assert L.loss_ablation_effects(RES) in section
    png = ROOT / "docs" / "loss_ablation.png"
    assert "](../loss_ablation.png)" in section and png.read_bytes()[:4] == b"\x89PNG"


def test_the_robustness_terms_buy_what_the_results_page_says():
    # the page's reading, as inequalities on the shipped rows (apartments val and test)
    t = {n: r["table1"] for n, r in RES["variants"].items()}
    for sp in ("val", "test"):
        assert t["rank+sim"][sp]["min_crop_mse"] < 0.6 * t["rank"][sp]["min_crop_mse"], sp
        assert t["rank+expo"][sp]["exposure_over"] > t["rank"][sp]["exposure_over"] + 0.3, sp
        assert t["full"][sp]["exposure"] > 0.95 and t["full"][sp]["min_crop_mse"] < t["rank"][sp]["min_crop_mse"], sp
        ranks = [t[n][sp]["ava_cross_view"] for n in t]
        assert max(ranks) - min(ranks) < 0.02, sp  # the ranking rows barely move
    assert t["rank+expo"]["lofts"]["min_crop_mse"] > 2 * t["rank"]["lofts"]["min_crop_mse"]
