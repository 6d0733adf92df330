"""Table II per look (evaluation/breakdown.py and `autophoto breakdown`): episodes regrouped by the
mood, family and palette of their scenes, each group summarised as the protocol does."""

from __future__ import annotations

import json

import pytest

from autophoto.cli import main
from autophoto.evaluation.breakdown import breakdown, breakdown_markdown, scene_looks
from autophoto.evaluation.protocol import summarize
from autophoto.world.scenes import make_scene

SCENES = [("apartments", 1000), ("apartments", 1001), ("apartments", 1002), ("lofts", 2000)]


def _record(key, i, success, forced, steps):
    fam, seed = key
    return {"scene": f"{fam}/{seed}", "family": fam, "scene_seed": seed, "episode": i, "start_pose": [0, 0, 0],
            "final_pose": [0, 0, 0], "start_score": 0.0, "final_score": 0.5 * success, "tau": 0.2,
            "success": bool(success), "better_than_init": bool(success), "steps": steps, "probes": 0,
            "collisions": 0, "forced_capture": bool(forced), "trajectory": []}


def _results():
    eps = {"autophoto": [], "random": []}
    for j, key in enumerate(SCENES):
        for i in range(4):
            eps["autophoto"].append(_record(key, i, success=(i + j) % 3 != 0, forced=i == 3 and j == 3, steps=5 + i))
            eps["random"].append(_record(key, i, success=i == 0, forced=False, steps=1))
    return {"config": {"scenes": [list(k) for k in SCENES], "env_kwargs": {}}, "episodes": eps}


def test_groups_by_the_scenes_own_mood():
    res = _results()
    rows = breakdown(res, by="family,mood")
    moods = {f"{f}/{s}": make_scene(f, s).mood for f, s in SCENES}
    for r in rows:
        mine = [e for e in res["episodes"][r["method"]]
                if e["family"] == r["family"] and moods[e["scene"]] == r["mood"]]
        assert mine and r["n"] == len(mine)
        assert {k: r[k] for k in summarize(mine)} == summarize(mine)
        assert r["scenes"] == len({e["scene"] for e in mine})
    # every episode lands in exactly one group, methods in the results' order
    assert sum(r["n"] for r in rows if r["method"] == "autophoto") == 16
    assert [r["method"] for r in rows] == sorted([r["method"] for r in rows], key=["autophoto", "random"].index)
    table = breakdown_markdown(rows)
    assert table.splitlines()[0].startswith("| method | family | mood | scenes | N |")
    assert len(table.splitlines()) == 2 + len(rows)


def test_the_looks_are_the_scenes_own_and_the_forced_captures_are_counted():
    looks = scene_looks(SCENES)
    for f, s in SCENES:
        sc = make_scene(f, s)
        assert looks[f"{f}/{s}"] == {"family": f, "mood": sc.mood, "palette": sc.palette, "sparse": bool(sc.sparse)}
    rows = breakdown(_results(), by="scene", methods=["autophoto"])
    assert [r["scene"] for r in rows] == sorted(f"{f}/{s}" for f, s in SCENES)
    loft = next(r for r in rows if r["scene"] == "lofts/2000")
    assert loft["forced_capture_rate"] == 0.25 and loft["n"] == 4


def test_bad_groupings_and_methods_are_refused():
    res = _results()
    with pytest.raises(ValueError, match="cannot group by colour.*family, mood, palette"):
        breakdown(res, by="family,colour")
    with pytest.raises(ValueError, match="no episodes of greedy.*autophoto, random"):
        breakdown(res, methods=["greedy"])
    with pytest.raises(ValueError, match="hold no episodes"):
        breakdown({"config": {}, "episodes": {}})


def test_cli_prints_the_table_and_writes_json(tmp_path, capsys):
    path = tmp_path / "t2.json"
    path.write_text(json.dumps(_results()))
    out = tmp_path / "by_mood.json"
    assert main(["breakdown", "--results", str(path), "--by", "mood", "--methods", "autophoto", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| method | mood | scenes | N |" in text
    got = json.loads(out.read_text())
    assert got["by"] == "mood" and {r["method"] for r in got["rows"]} == {"autophoto"}
    assert sum(r["n"] for r in got["rows"]) == 16
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"config": {"scenes": [["apartments", 1]]},
                               "episodes": {"autophoto": [{"scene": "apartments/1"}]}}))
    assert main(["breakdown", "--results", str(bad)]) == 2
    assert f"{bad}: episode 0 of 'autophoto' lacks family (and " in capsys.readouterr().err


def test_behaviour_says_where_the_episodes_ended():
    from autophoto.evaluation.breakdown import behaviour, behaviour_markdown, episode_behaviour, scene_rooms

    key = ("apartments", 1000)  # bedroom x < 2.91, kitchen/dining 2.91-7.6 (y > 2.85)
    rooms = scene_rooms([key])
    stay = {**_record(key, 0, True, False, 3), "start_pose": [1.5, 3.0, 90], "final_pose": [1.5, 3.0, 60],
            "trajectory": [[1.5, 3.0, 90], [1.5, 3.0, 60]]}
    walk = {**_record(key, 1, False, False, 4), "start_pose": [2.5, 3.0, 0], "final_pose": [3.25, 3.0, 0],
            "trajectory": [[2.5, 3.0, 0], [2.75, 3.0, 0], [3.0, 3.0, 0], [3.25, 3.0, 0]]}
    b = episode_behaviour(walk, rooms["apartments/1000"])
    assert b["changed_room"] and not b["start_spot"] and abs(b["distance_m"] - 0.75) < 1e-9
    assert episode_behaviour(stay, rooms["apartments/1000"]) == {
        "distance_m": 0.0, "start_spot": True, "heading_change_deg": 30, "changed_room": False}
    res = {"config": {"scenes": [list(key)]}, "episodes": {"autophoto": [stay, walk]}}
    (row,) = behaviour(res, by="family", rooms=rooms)
    assert (row["start_spot_rate"], row["changed_room_rate"], row["same_heading_rate"]) == (0.5, 0.5, 0.5)
    assert row["turn_share"] == 0.25 and row["median_distance_m"] == 0.375 and row["success_rate"] == 0.5
    assert "| autophoto | apartments | 2 | 50.0 |" in behaviour_markdown([row], by="family")
    # without trajectories the share of turns is unknown, not zero
    (row,) = behaviour({**res, "episodes": {"autophoto": [{**stay, "trajectory": []}, walk]}}, by="family", rooms=rooms)
    assert row["turn_share"] is None


def test_cli_behaviour_table(tmp_path, capsys):
    path = tmp_path / "t2.json"
    path.write_text(json.dumps(_results()))
    assert main(["breakdown", "--results", str(path), "--by", "family", "--behaviour"]) == 0
    text = capsys.readouterr().out
    assert "from the start spot (%)" in text and "| autophoto | lofts | 4 |" in text
