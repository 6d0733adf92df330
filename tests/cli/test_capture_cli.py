"""The main job (capture), the evaluate/study/capture CLI, and Table II across budget rules."""

from __future__ import annotations

import json
import os

import pytest
from conftest import CAPTURE_KEY, ScriptedAgent

import autophoto  # noqa: F401
from autophoto.cli import main

KEY = CAPTURE_KEY
_ScriptedAgent = ScriptedAgent


@pytest.mark.slow
def test_capture_writes_every_output(scorer, tmp_path):
    from autophoto.viz.capture import capture

    res = capture(*KEY, out=tmp_path / "cap", agent=_ScriptedAgent(), scorer=scorer, bank_cache=tmp_path,
                  bank_size=60, size=32, photo_size=64, html=True)
    for f in ("initial.png", "captured.png", "filmstrip.png", "topdown.png", "replay.html", "result.json"):
        assert (tmp_path / "cap" / f).stat().st_size > 0, f
    saved = json.loads((tmp_path / "cap" / "result.json").read_text())
    assert saved["steps"] == 4 and saved["success"] == (saved["final_score"] > saved["tau"])
    names = [s["action_name"] for s in saved["trajectory"]]
    assert names[0] is None and names[-1] == "capture" and len(names) == 5
    assert res["start"] == saved["trajectory"][0]["pose"]
    # the start is the protocol's first seeded start of the scene
    from autophoto.evaluation.protocol import start_states

    assert tuple(res["start"]) == tuple(start_states(KEY, 1, seed=0)[0]["pose"])
    import cv2

    assert cv2.imread(str(tmp_path / "cap" / "captured.png")).shape == (64, 64, 3)


def test_capture_rejects_a_bad_pose(scorer, tmp_path):
    from autophoto.viz.capture import capture

    with pytest.raises(ValueError, match="not navigable"):
        capture(*KEY, out=tmp_path / "c", agent=_ScriptedAgent(), scorer=scorer, bank_cache=tmp_path, bank_size=60,
                size=32, photo_size=32, html=False, pose=(-50.0, -50.0, 0))


def test_cli_reports_bad_input(capsys):
    assert main(["evaluate", "--methods", "random,magic"]) == 2
    err = capsys.readouterr().err
    assert "magic" in err and "known methods" in err
    assert main(["capture", "--pose", "1,2", "--out", "/tmp/x"]) == 2
    assert "X,Y,YAW" in capsys.readouterr().err
    assert main(["capture", "--family", "castles"]) == 2
    assert "unknown scene family 'castles'" in capsys.readouterr().err
    assert main(["evaluate", "--methods", "random", "--family", "apartments"]) == 2
    assert "--seeds" in capsys.readouterr().err


@pytest.mark.slow
def test_table2_rows_for_both_budget_rules(scorer, tmp_path):
    from autophoto.agents.baselines import make_baseline
    from autophoto.evaluation import protocol as P

    kw = dict(scorer=scorer, bank_cache=tmp_path, progress=False)

    def config(rule):
        return P.eval_config([KEY], bank_size=60, size=32, episodes_per_scene=2, n_envs=1, budget_rule=rule)

    moves = P.evaluate({"greedy": make_baseline("greedy")}, config("moves"), **kw)
    acts = P.evaluate({"greedy": make_baseline("greedy")}, config("actions"), **kw)
    both = P.combine_budget_rules({"moves": moves, "actions": acts})
    assert set(both["methods"]) == {"greedy", "greedy@actions"}
    # under 16 actions Greedy cannot afford one round of 8 probes + undos: it captures at once
    assert all(r["steps"] == 1 for r in both["episodes"]["greedy@actions"])
    md = P.table2_markdown(both)
    assert "| Greedy |" in md and "| Greedy (16 actions) |" in md and "16 actions (marked" in md
    with pytest.raises(ValueError, match="budget rule"):
        P.combine_budget_rules({"actions": moves})


@pytest.mark.slow
def test_evaluation_capture_draws_only_through_its_pictures_callback(scorer, tmp_path):
    """evaluation/ imports no viz: its capture writes the photographs and result.json, and whatever
    the ``pictures`` callback draws into the staging folder (viz.capture passes the filmstrip, map
    and replay)."""
    from autophoto.evaluation.capture import capture

    kw = dict(agent=_ScriptedAgent(), scorer=scorer, bank_cache=tmp_path, bank_size=60, size=32, photo_size=32)
    bare = capture(*KEY, out=tmp_path / "bare", **kw)
    assert sorted(p.name for p in (tmp_path / "bare").iterdir()) == [".autophoto.json", "captured.png", "initial.png",
                                                                        "result.json"]
    assert list(bare["files"]) == ["initial", "captured", "result"]
    seen = []

    def pictures(stage, ep):
        seen.append((stage.name, len(ep.steps), ep.tau, ep.agent, len(ep.poses)))
        (stage / "topdown.png").write_bytes(b"a map")
        return {"topdown": "topdown.png"}

    res = capture(*KEY, out=tmp_path / "c", pictures=pictures, **kw)
    from autophoto._io import parse_temp

    assert seen == [(seen[0][0], 5, res["tau"], "scripted", 5)]
    stage = parse_temp(seen[0][0])  # a marked staging folder of this process, for the set c
    assert stage["kind"] == "staging" and stage["target"] == "c" and stage["pid"] == os.getpid()
    assert list(res["files"]) == ["initial", "captured", "topdown", "result"]
    assert (tmp_path / "c" / "topdown.png").read_bytes() == b"a map"
    with pytest.raises(ValueError, match="a capture set holds only"):
        capture(*KEY, out=tmp_path / "d", pictures=lambda stage, ep: {"x": "../elsewhere.png"}, **kw)
    assert not (tmp_path / "d").exists()
