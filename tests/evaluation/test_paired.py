"""Paired comparison of evaluations from the same starts (autophoto.evaluation.paired)."""

from __future__ import annotations

import json
import math

import pytest

from autophoto.evaluation.paired import compare, compare_markdown


def _results(successes, steps=None, poses=None, method="autophoto"):
    eps = []
    for i, s in enumerate(successes):
        eps.append({"scene": f"apartments/{500 + i // 2}", "family": "apartments", "scene_seed": 500 + i // 2,
                    "episode": i % 2, "start_pose": (poses or {}).get(i, [0.5 * i, 1.0, 90]),
                    "final_pose": [0.5 * i, 1.0, 90], "start_score": 0.5, "success": bool(s),
                    "better_than_init": bool(s), "steps": (steps or [3] * len(successes))[i],
                    "final_score": 1.0 if s else 0.4, "tau": 0.7, "probes": 0, "collisions": 0,
                    "forced_capture": False})
    return {"config": {"scenes": [["apartments", 500 + k] for k in range((len(successes) + 1) // 2)]},
            "episodes": {method: eps}}


def test_paired_difference_and_its_error_by_hand():
    a = [1, 0, 1, 0, 1, 1]
    b = [1, 1, 1, 0, 1, 0]
    rows = compare({"a": _results(a), "b": _results(b, steps=[1, 2, 3, 4, 5, 6])})
    ra, rb = rows
    assert ra["name"] == "a" and ra["diff"] == 0.0 and ra["success"] == pytest.approx(4 / 6)
    assert ra["success_se"] == pytest.approx(math.sqrt((4 / 6) * (2 / 6) / 6))
    d = [0, 1, 0, 0, 0, -1]  # b - a, pair by pair
    mean = sum(d) / 6
    sd = math.sqrt(sum((x - mean) ** 2 for x in d) / 5)
    assert rb["diff"] == pytest.approx(mean) and rb["diff_se"] == pytest.approx(sd / math.sqrt(6))
    assert (rb["median_steps"], rb["mean_steps"]) == (3.5, 3.5)
    assert rb["failure_gap"] == pytest.approx(0.4 - 0.7) and rb["forced_capture_rate"] == 0.0
    # the pairing, not the order of the records, decides: shuffled records give the same rows
    shuffled = _results(b, steps=[1, 2, 3, 4, 5, 6])
    shuffled["episodes"]["autophoto"].reverse()
    assert compare({"a": _results(a), "b": shuffled}) == rows
    table = compare_markdown(rows)
    assert "| a | 6 | 66.7 ± 19.2 | base |" in table
    assert "| b | 6 | 66.7 ± 19.2 | +0.0 ± 25.8 | 4 / 3.5 | -0.30 | 0.0 |" in table


def test_runs_that_are_not_paired_are_refused():
    with pytest.raises(ValueError, match="same episodes"):
        compare({"a": _results([1, 0, 1, 0]), "b": _results([1, 0, 1])})
    with pytest.raises(ValueError, match="different poses"):
        compare({"a": _results([1, 0, 1, 0]), "b": _results([1, 0, 1, 0], poses={2: [9.0, 9.0, 0]})})
    with pytest.raises(ValueError, match="methods there: autophoto"):
        compare({"a": _results([1, 0])}, method="imitation")
    bad = _results([1, 0])
    del bad["episodes"]["autophoto"][1]["tau"]
    with pytest.raises(ValueError, match="lacks tau"):
        compare({"a": bad})


def test_cli_compare_prints_the_table_and_writes_json(tmp_path, capsys):
    from autophoto.cli import main

    pa, pb = tmp_path / "a.json", tmp_path / "b.json"
    pa.write_text(json.dumps(_results([1, 0, 1, 0])))
    pb.write_text(json.dumps(_results([1, 1, 1, 0])))
    assert main(["compare", str(pa), str(pb), "--names", "base,more", "--json", str(tmp_path / "c.json")]) == 0
    out = capsys.readouterr().out
    assert "| more | 4 | 75.0 ± 21.7 | +25.0 ± 25.0 |" in out
    rows = json.loads((tmp_path / "c.json").read_text())["rows"]
    assert [r["name"] for r in rows] == ["base", "more"]
    assert main(["compare", str(pa), str(pb), "--names", "x"]) != 0
    assert "one name a file" in capsys.readouterr().err
