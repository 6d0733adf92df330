"""Bad command-line input fails at once, with an error naming the flag and the limit (issue 11, item 4).

Every check here must fire before any scene is rendered or any set generated, so each test takes
well under a second."""

from __future__ import annotations

import json

import pytest
from conftest import cli_error, usage_error

from autophoto import cli
from autophoto.world.scenes import MAX_SEEDS, parse_seeds


def _usage_error(argv, capsys) -> str:
    return usage_error(argv, capsys)


def _error(argv, capsys) -> str:
    return cli_error(argv, capsys, one_line=False)


@pytest.fixture()
def a_file(tmp_path):
    f = tmp_path / "a-file"
    f.write_text("x")
    return f


# ------------------------------------------------------------------------------ bounds
@pytest.mark.parametrize("argv, flag, limit", [
    (["capture", "--start", "1000000000"], "--start", "[0, 9999]"),
    (["capture", "--start", "-1"], "--start", "[0, 9999]"),
    (["capture", "--photo-size", "0"], "--photo-size", "[8, 4096]"),
    (["bank", "build", "--max-scenes", "0"], "--max-scenes", ">= 1"),
    (["bank", "build", "--max-scenes", "-1"], "--max-scenes", ">= 1"),
    (["bank", "build", "--n", "1"], "--n", "[2, 100000]"),
    (["scenes", "show", "--steps", "-1"], "--steps", "[0, 10000]"),
    (["scenes", "gallery", "--views", "0"], "--views", "[1, 64]"),
    (["scenes", "gallery", "--size", "0"], "--size", "[8, 4096]"),
    (["scenes", "info", "--seed", "-1"], "--seed", "[0, 2147483647]"),
    (["evaluate", "--episodes-per-scene", "0"], "--episodes-per-scene", "[1, 10000]"),
    (["evaluate", "--n-envs", "0"], "--n-envs", "[1, 256]"),
    (["evaluate", "--budget-limit", "-1"], "--budget-limit", "[0, 100]"),
    (["study", "--photos", "0"], "--photos", "[1, 100000]"),
    (["study", "--participants", "-3"], "--participants", "[1, 100000]"),
    (["aesthetics", "train", "--out", "x", "--iterations", "0"], "--iterations", "[1, 100000000]"),
    (["aesthetics", "train", "--out", "x", "--threads", "0"], "--threads", "[1, 1024]"),
    (["data", "cpc-like", "--out", "x", "--n", "2", "--hfov", "nan"], "--hfov", "[30, 150]"),
    (["data", "cpc-like", "--out", "x", "--n", "2", "--crops", "1"], "--crops", "[2, 1000]"),
    (["bench", "render", "--min-time", "0"], "--min-time", "[0.01, 3600]"),
    (["tour", "--steps", "abc"], "--steps", "integer"),
])
def test_out_of_range_numbers_name_the_flag_and_its_limit(argv, flag, limit, capsys):
    err = _usage_error(argv, capsys)
    assert f"error: {flag}: must be" in err and limit in err


def test_bank_n_error_names_n_not_k(capsys):
    err = _usage_error(["bank", "build", "--n", "1"], capsys)
    assert "--n" in err and "k must" not in err


def test_seed_lists_are_bounded_and_non_negative(capsys):
    with pytest.raises(ValueError, match=f"99999999 seeds; at most {MAX_SEEDS}"):
        parse_seeds("1-99999999")
    with pytest.raises(ValueError, match="1002 seeds"):
        parse_seeds("0-999,5,6")
    with pytest.raises(ValueError, match=r"integers in \[0, "):
        parse_seeds("-3")
    assert parse_seeds("0-2, 7") == [0, 1, 2, 7]
    err = _usage_error(["evaluate", "--family", "lofts", "--seeds", "1-99999999"], capsys)
    assert "--seeds" in err and str(MAX_SEEDS) in err


def test_start_states_are_bounded_before_any_scene_is_built():
    from autophoto.evaluation.protocol import MAX_START_STATES, start_states

    with pytest.raises(ValueError, match=f"at most {MAX_START_STATES} start states"):
        start_states(("lofts", 2003), 1_000_000_001)


def test_a_config_field_out_of_range_is_refused_by_the_config(capsys):
    err = _usage_error(["train", "--out", "x", "--total-steps", "-5"], capsys)
    assert "total_steps must be >= 1" in err


# ------------------------------------------------------------------------------ --pose with negatives
def test_pose_takes_negative_coordinates_with_or_without_equals(capsys):
    for argv in (["capture", "--pose", "-1,-1.5,0"], ["capture", "--pose=-1,-1.5,0"]):
        assert cli.parse_command(argv).pose == (-1.0, -1.5, 0.0)
    err = _usage_error(["capture", "--pose", "-1,-1", "--out", "x"], capsys)  # two values of three
    assert "--pose: must be X,Y,YAW" in err
    assert "finite" in _error(["capture", "--pose", "nan,1,0"], capsys)


# ------------------------------------------------------------------------------ output paths, checked first
@pytest.mark.parametrize("argv, flag", [
    (["capture", "--out", "{file}"], "--out"),
    (["capture", "--bank-cache", "{file}/banks"], "--bank-cache"),
    (["evaluate", "--methods", "random", "--json", "{file}/out.json"], "--json"),
    (["evaluate", "--methods", "random", "--figures", "{file}"], "--figures"),
    (["evaluate", "--methods", "random", "--checkpoint", "{file}/ck"], "--checkpoint"),
    (["study", "--json", "{file}/s.json"], "--json"),
    (["scenes", "show", "--html", "{file}/s.html"], "--html"),
    (["scenes", "gallery", "--out", "{file}/g.png"], "--out"),
    (["aesthetics", "train", "--out", "{file}"], "--out"),
    (["aesthetics", "train", "--out", "{tmp}/run", "--data", "{file}"], "--data"),
    (["aesthetics", "evaluate", "--json", "{file}/t1.json"], "--json"),
    (["data", "ava-like", "--out", "{file}", "--n", "2"], "--out"),
    (["bank", "build", "--cache", "{file}"], "--cache"),
    (["train", "--out", "{file}"], "--out"),
    (["imitation", "train", "--out", "{tmp}/im", "--bank-cache", "{file}"], "--bank-cache"),
    (["tour", "--out", "{file}/tour"], "--out"),
])
def test_unwritable_output_paths_fail_before_any_work(argv, flag, a_file, tmp_path, capsys):
    argv = [a.format(file=a_file, tmp=tmp_path) for a in argv]
    err = _error(argv, capsys)
    assert f"autophoto: error: {flag} " in err and ("is a file" in err or "not a folder" in err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]  # nothing was created


def test_output_path_reasons(tmp_path, capsys, monkeypatch):
    assert "is a folder" in _error(["evaluate", "--json", str(tmp_path)], capsys)
    assert "unknown image type '.xyz'" in _error(["scenes", "gallery", "--out", str(tmp_path / "g.xyz")], capsys)
    err = _error(["capture", "--out", str(tmp_path / ("n" * 300))], capsys)
    assert "error: --out " in err and "too long" in err  # ENAMETOOLONG, said before any work
    assert "/etc/passwd is a file" in _error(["capture", "--out", "/etc/passwd/x"], capsys)  # fails for root too
    from autophoto.cli import _base

    monkeypatch.setattr(_base.os, "access", lambda *a, **k: False)  # a read-only folder (root can write anywhere)
    assert f"no write permission in {tmp_path}" in _error(["capture", "--out", str(tmp_path / "new")], capsys)


def test_an_oserror_during_a_command_is_one_line(monkeypatch, capsys):
    from autophoto.cli import scenes

    def full(self):
        raise OSError(28, "No space left on device", "/data/out.json")

    monkeypatch.setattr(scenes.Info, "run", full)
    err = _error(["scenes", "info"], capsys)
    assert "autophoto: error: /data/out.json: No space left on device" in err


# ------------------------------------------------------------------------------ input artifacts, checked first
def test_corrupt_weights_fail_before_the_held_out_sets(tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x00not a checkpoint" * 100)
    err = _error(["aesthetics", "evaluate", "--weights", str(bad), "--data", str(tmp_path / "data")], capsys)
    assert str(bad) in err
    assert not (tmp_path / "data").exists()  # no held-out set was generated


_REC = {"scene": "lofts/2000", "family": "lofts", "scene_seed": 2000, "episode": 0, "start_pose": [4.6, 5.55, 260],
        "final_pose": [4.55, 5.3, 330], "start_score": 1.9, "final_score": 3.4, "tau": 2.9, "success": True,
        "better_than_init": True, "steps": 17, "probes": 0, "collisions": 2, "forced_capture": False}


def _res(**rec):
    return json.dumps({"config": {"scenes": [["lofts", 2000]]}, "episodes": {"autophoto": [{**_REC, **rec}]}})


@pytest.mark.parametrize("content, why", [
    ('{"episodes": {"autophoto": []},\n', "not valid JSON (Expecting property name enclosed in double quotes at line 2"),
    ("[1, 2]", "a results file is a JSON object with 'config' and 'episodes', got a list"),
    ('{"episodes": {"autophoto": [{"scene": "lofts/2000"}]}}', "no 'config'"),
    ('{"episodes": {"greedy": [' + json.dumps(_REC) + ']}, "config": {"scenes": [["lofts", 2000]]}}',
     "holds no episodes of 'autophoto' (it has: greedy)"),
    ('{"episodes": {"autophoto": []}, "config": {"scenes": [["lofts", 2000]]}}',
     "episodes of 'autophoto': must not be empty"),
    (_res(final_pose=None), "episode 0 of 'autophoto', final_pose: must be a list [x, y, yaw] of three numbers"),
    (_res(start_pose=[0, 0]), "episode 0 of 'autophoto', start_pose: must be a list [x, y, yaw] of three numbers"),
])
def test_study_results_with_a_wrong_schema_name_the_file_and_the_problem(content, why, tmp_path, capsys):
    f = tmp_path / "res.json"
    f.write_text(content)
    err = _error(["study", "--results", str(f)], capsys)
    assert str(f) in err and why in err


def test_study_results_missing_binary_or_folder(tmp_path, capsys):
    assert "no such results file" in _error(["study", "--results", str(tmp_path / "none.json")], capsys)
    assert "is a folder" in _error(["study", "--results", str(tmp_path)], capsys)
    (tmp_path / "w.pt").write_bytes(b"\xff\xfe\x00\x81" * 10)
    assert "not a text file" in _error(["study", "--results", str(tmp_path / "w.pt")], capsys)


@pytest.mark.parametrize("card, why", [
    ({"metrics": [1, 2]}, "its 'metrics' must be an object (name -> value), got a list"),
    ([1], "a card must be a JSON object"),
    ("{broken", "not valid JSON"),
])
def test_record_cards_check_the_card_before_the_evaluation(card, why, tmp_path, capsys):
    agent = tmp_path / "agent.pt"
    agent.write_bytes(b"not loaded: the card is checked first")
    (tmp_path / "agent.json").write_text(card if isinstance(card, str) else json.dumps(card))
    common = ["--agent", str(agent), "--family", "lofts", "--seeds", "2000", "--episodes-per-scene", "1",
              "--bank-cache", str(tmp_path / "banks")]
    for argv in (["evaluate", "--methods", "autophoto", "--record-cards"], ["study", "--record-card"]):
        err = _error(argv + common, capsys)
        assert str(tmp_path / "agent.json") in err and why in err
    assert not (tmp_path / "banks").exists()  # nothing ran


def test_study_record_card_on_a_baseline_fails_before_the_study(tmp_path, capsys):
    err = _error(["study", "--method", "random", "--record-card", "--family", "lofts", "--seeds", "2000",
                  "--bank-cache", str(tmp_path / "banks")], capsys)
    assert "has none" in err and not (tmp_path / "banks").exists()


def test_no_command_takes_a_world_and_heldout_split_options(capsys):
    from autophoto.aesthetics.recipe import HELDOUT_SPLITS
    from autophoto.cli.aesthetics import HELDOUT_CHOICES

    assert set(HELDOUT_CHOICES) == set(HELDOUT_SPLITS)
    for argv in (["scenes", "info"], ["scenes", "gallery"], ["scenes", "show"], ["aesthetics", "evaluate"],
                 ["aesthetics", "train", "--out", "x"], ["data", "ava-like", "--out", "x", "--n", "3"],
                 ["data", "cpc-like", "--out", "x", "--n", "3"], ["bank", "build"],
                 ["bank", "levels", "--split", "apartments/val"]):
        assert not hasattr(cli.parse_command(argv), "world")
        err = _usage_error(argv + ["--world", "2"], capsys)
        assert "Unrecognized options: --world" in err
    assert cli.parse_command(["aesthetics", "evaluate", "--split", "lofts"]).split == "lofts"
    assert "bogus" in _usage_error(["aesthetics", "evaluate", "--split", "bogus"], capsys)


def test_scenes_info_is_the_scene_make_scene_builds(capsys):
    import json

    from autophoto.cli import main
    from autophoto.world import make_scene

    assert main(["scenes", "info", "--family", "apartments", "--seed", "4", "--json"]) == 0
    meta = json.loads(capsys.readouterr().out)
    assert meta["hash"] == make_scene("apartments", 4).hash


def test_aesthetics_train_init_is_checked_before_any_work(tmp_path, capsys):
    from autophoto.cli import main

    rc = main(["aesthetics", "train", "--out", str(tmp_path / "run"), "--init", str(tmp_path / "nope.pt"),
               "--mode", "full"])
    assert rc != 0
    assert "--init" in capsys.readouterr().err
    assert not (tmp_path / "run" / "data").exists()  # no set was generated
