"""autophoto.env.levels: score levels and tau per scene, grouped by family, mood or palette."""

from __future__ import annotations

import numpy as np
import pytest

from autophoto.constants import TAU_K, VIEW_BANK_SIZE
from autophoto.env.levels import format_levels, region_k, score_levels, summarise_levels
from autophoto.env.threshold import build_bank, threshold
from autophoto.world import make_scene


def test_region_k_keeps_the_papers_share_of_the_home():
    assert region_k(VIEW_BANK_SIZE) == TAU_K
    assert region_k(500) == 25
    assert region_k(10) == 2


@pytest.mark.slow
def test_score_levels_rows_match_the_bank(scorer, tmp_path):
    keys = [("apartments", 3), ("lofts", 2001)]
    rows = score_levels(keys, scorer, n=40, cache_dir=tmp_path, progress=False)
    assert [r["scene"] for r in rows] == ["apartments/3", "lofts/2001"] and "world" not in rows[0]
    r = rows[0]
    scene = make_scene("apartments", 3)
    assert (r["mood"], r["palette"], r["sparse"]) == (scene.mood, scene.palette, scene.sparse)
    bank = build_bank(scene, scorer.score, scorer.hash, n=40, cache_dir=tmp_path, progress=False)
    assert r["mean"] == pytest.approx(bank.scores.mean())
    assert r["std"] == pytest.approx(bank.scores.std())
    taus = [threshold(bank, bank.poses[i], "knn", region_k(40)) for i in range(40)]
    assert r["tau"] == pytest.approx(np.mean(taus))
    assert r["tau_p10"] <= r["tau"] and 0.0 <= r["tau_below_zero"] <= 1.0


def test_summarise_groups_and_formats():
    rows = [{"family": "a", "mood": m, "mean": mu, "tau": t} for m, mu, t in
            [("night", -1.0, -0.5), ("night", 0.0, 0.5), ("day", 1.0, 2.0)]]
    s = summarise_levels(rows, by="mood")
    assert [g["mood"] for g in s] == ["day", "night"]
    night = s[1]
    assert night["scenes"] == 2 and night["tau"] == pytest.approx(0.0) and night["tau_min"] == -0.5
    assert night["tau_below_zero"] == 1
    assert night["tau_se"] == pytest.approx(np.std([-0.5, 0.5], ddof=1) / np.sqrt(2))
    s2 = summarise_levels(rows, by=("family", "mood"))
    assert {(g["family"], g["mood"]) for g in s2} == {("a", "day"), ("a", "night")}
    md = format_levels(s)
    assert md.splitlines()[0].startswith("| mood | scenes") and "| night | 2 |" in md


@pytest.mark.slow
def test_bank_levels_cli(tmp_path, capsys):
    import json

    from autophoto.cli import main

    out = tmp_path / "levels.json"
    assert main(["bank", "levels", "--split", "apartments/val", "--max-scenes", "2", "--n", "20",
                 "--cache", str(tmp_path / "banks"), "--json", str(out), "--quiet", "--by", "split",
                 "--by", "split+mood"]) == 0
    text = capsys.readouterr().out
    assert "| split | scenes | mean score | mean tau |" in text and "| split | mood | scenes |" in text
    data = json.loads(out.read_text())
    assert "world" not in data and [r["scene"] for r in data["rows"]] == ["apartments/500", "apartments/501"]
    assert all(r["split"] == "apartments/val" and r["k"] == 2 for r in data["rows"])
