"""Shipping a results table (autophoto.cards.ship_results / load_shipped_results and
tools/ship_ablations.py): gzipped JSON with a card that holds its checksum, read back only after
the check, refused when corrupt, of another kind, unfinished or made in quick mode."""

from __future__ import annotations

import gzip
import importlib.util
import json
from pathlib import Path

import pytest

from autophoto import _io, cards
from autophoto._io import ArtifactError
from autophoto.aesthetics import loss_ablation as L
from autophoto.evaluation import ablate as A

ROOT = Path(__file__).resolve().parents[2]


def _tool():
    spec = importlib.util.spec_from_file_location("ship_ablations", ROOT / "tools" / "ship_ablations.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_shipped_results_file_round_trips_verified_and_refuses_corruption_and_other_kinds(tmp_path):
    dest = tmp_path / "t.gz"
    res = {"kind": "demo", "rows": [1, 2, 3]}
    cards.ship_results(json.dumps(res), dest, {"command": "make it", "config": {}}, "table3")
    card = json.loads((tmp_path / "t.json").read_text())
    assert card["artifact"] == "t.gz" and card["sha256"] == _io.sha256_file(dest) and card["command"] == "make it"
    assert card["kind"] == "table3" and card["schema"] == cards.SCHEMA
    assert dest.read_bytes()[:2] == b"\x1f\x8b"
    assert cards.load_shipped_results(dest, kind="demo") == res
    with pytest.raises(ValueError, match="holds 'demo' results, not 'table3'"):
        cards.load_shipped_results(dest, kind="table3")
    assert cards.load_shipped_results(tmp_path / "none.gz") is None
    data = bytearray(dest.read_bytes())
    data[-10] ^= 0xFF
    dest.write_bytes(bytes(data))
    with pytest.raises(ArtifactError, match="does not match its card"):
        cards.load_shipped_results(dest)
    with pytest.raises(ValueError, match="ends in .gz"):
        cards.ship_results("{}", tmp_path / "t2.json", {}, "table2")


def test_gzipped_json_is_bounded_when_inflated(tmp_path):
    bomb = tmp_path / "bomb.gz"
    bomb.write_bytes(gzip.compress(b" " * 5000 + b"{}"))
    with pytest.raises(ValueError, match="inflates past"):
        _io.read_json_gz(bomb, max_bytes=1024)
    assert _io.read_json_gz(bomb) == {}
    (tmp_path / "bad.gz").write_bytes(b"not gzip at all")
    with pytest.raises(ValueError, match="not a readable results file"):
        _io.read_json_gz(tmp_path / "bad.gz")


def _loss_results(variants, quick=False):
    cfg = L.LossAblationConfig().to_json()
    t1 = {"exposure": 0.9, "min_crop_mse": 0.05, "furnished_spearman": 0.8}
    return {"kind": L.LOSS_ABLATION_KIND, "command": "autophoto aesthetics ablate-loss", "config": cfg,
            "data": {"ava": {}, "cpc": {}}, "quick": quick, "versions": {},
            "variants": {v: {"label": L.LOSS_VARIANTS[v].label, "table1": {s: t1 for s in cfg["splits"]}}
                         for v in variants}}


def test_the_tool_ships_a_finished_loss_ablation_and_refuses_an_unfinished_or_quick_one(tmp_path, monkeypatch):
    tool = _tool()
    dest = tmp_path / "weights" / "loss-ablation.gz"
    monkeypatch.setattr(L, "SHIPPED_LOSS_ABLATION", dest)
    grid = tmp_path / "grid"
    grid.mkdir()
    (grid / "loss_ablation.json").write_text(json.dumps(_loss_results(["rank", "full"])))
    with pytest.raises(SystemExit, match="variants not finished: rank\\+sim"):
        tool.main(["loss", str(grid), "--command", "c", "--figure", ""])
    assert not dest.exists()
    (grid / "loss_ablation.json").write_text(json.dumps(_loss_results(list(L.LOSS_VARIANTS), quick=True)))
    with pytest.raises(SystemExit, match="quick-mode grid"):
        tool.main(["loss", str(grid), "--command", "c", "--figure", ""])
    (grid / "loss_ablation.json").write_text(json.dumps(_loss_results(list(L.LOSS_VARIANTS))))
    fig = tmp_path / "docs" / "loss_ablation.png"
    assert tool.main(["loss", str(grid), "--command", "autophoto aesthetics ablate-loss",
                      "--figure", str(fig)]) == 0
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and fig.stat().st_size > 20_000  # the results page's figure
    shipped = L.load_loss_ablation()
    assert set(shipped["variants"]) == set(L.LOSS_VARIANTS)
    card = json.loads(dest.with_suffix(".json").read_text())
    assert card["metrics"]["table1"]["full"]["val"]["exposure"] == 0.9 and card["data"]["missing"] == []
    assert "| rank only |" in card["metrics"]["markdown"]["test"]


def test_the_tool_refuses_a_table3_grid_with_points_missing(tmp_path, monkeypatch):
    tool = _tool()
    monkeypatch.setattr(A, "SHIPPED_TABLE3", tmp_path / "weights" / "table3.gz")
    grid = tmp_path / "grid"
    grid.mkdir()
    cfg = A.AblationConfig(agent=A.AblationConfig().agent.with_env({"tau_k": 50}), variants=("no-lstm", "full"))
    (grid / "ablate.json").write_text(json.dumps(cfg.to_json()))
    with pytest.raises(SystemExit, match="points not finished: no-lstm-s0, full-s0, full-s1, no-lstm-s1"):
        tool.main(["table3", str(grid), "--command", "c", "--figure", ""])
    assert tool.main(["table3", str(grid), "--command", "c", "--partial", "--figure", ""]) == 0  # an empty table, named so
    card = json.loads((tmp_path / "weights" / "table3.json").read_text())
    assert len(card["data"]["missing"]) == 4 and A.load_shipped_table3()["kind"] == A.TABLE3_KIND
