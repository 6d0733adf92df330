"""Inputs that would start long work, or crash in it, are refused first, in one line naming the
file or flag, the problem and the fix.

Each check fires before any view bank is built, episode run or photograph rendered, so every test
here takes a second or two."""

from __future__ import annotations

import pytest
from conftest import cli_error, usage_error

from autophoto import cli


def _usage_error(argv, capsys) -> str:
    return usage_error(argv, capsys)


def _error(argv, capsys) -> str:
    return cli_error(argv, capsys, one_line=True)


#: what each command needs besides the option under test
REQUIRED = {("train",): ["--out", "x"], ("imitation", "train"): ["--out", "x"], ("ablate",): ["--out", "x"],
            ("aesthetics", "train"): ["--out", "x"], ("aesthetics", "ablate-loss"): ["--out", "x"],
            ("data", "ava-like"): ["--out", "x", "--n", "2"], ("data", "cpc-like"): ["--out", "x", "--n", "2"],
            ("bank", "levels"): ["--split", "apartments/val"], ("agent", "export"): ["--out", "x.zip"],
            ("agent", "import"): ["--zip", "a.zip", "--out", "x.pt"], ("compare",): ["a.json"],
            ("breakdown",): ["--results", "a.json"], ("study", "serve"): ["--db", "s.sqlite"],
            ("study", "simulate"): ["--db", "s.sqlite"], ("study", "analyze"): ["--db", "s.sqlite"]}


@pytest.fixture()
def no_work(monkeypatch, tmp_path):
    """Every command's work replaced by a failure: an input that is not refused at parse time fails
    the test at once, instead of starting the work. Runs in ``tmp_path``."""
    monkeypatch.chdir(tmp_path)
    for words in cli.COMMANDS:
        monkeypatch.setattr(cli.command_class(words), "run", lambda self, w=words: pytest.fail(f"{w} started"))


# ------------------------------------------------------------------------------ config ranges
@pytest.mark.parametrize("command", [["train", "--out", "x"], ["evaluate"], ["capture"], ["study"],
                                     ["imitation", "train", "--out", "x"], ["ablate", "--out", "x"]])
@pytest.mark.parametrize("option, value, words", [
    ("max-actions", "-5", "max_actions must be an integer in [1, 10000], got -5"),
    ("bank-size", "1000000000", "bank_size must be an integer in [2, 100000]"),
    ("tau-radius", "0", "tau_radius must be a number in (0, 100], got 0.0"),
    ("reward.success", "1e9", "success must be a number in [-100, 100]"),
])
def test_env_values_out_of_their_range_are_refused_at_parse_time(command, option, value, words, no_work, capsys):
    prefix = "--agent.env." if command[0] == "ablate" else "--env."
    err = _usage_error([*command, prefix + option, value], capsys)
    assert words in err


def test_the_ranges_are_envconfigs_own():
    from autophoto.env import settings as S
    from autophoto.env.config import RANGES, EnvConfig
    from autophoto.env.rewards import RewardConfig

    assert set(RANGES) <= set(S.keys()) and S.ranges() == RANGES
    for key, r in RANGES.items():
        head, _, sub = key.rpartition(".")
        default = getattr(RewardConfig() if head else EnvConfig(), sub)
        assert r.contains(default), key  # the defaults lie in range
        with pytest.raises(S.SettingError, match=rf"{sub} must be {r.describe()[:10]}"):
            S.apply(EnvConfig(), {key: r.hi * 10 + 1})
    # Python users get the same refusal from the dataclasses themselves
    with pytest.raises(ValueError, match=r"max_actions must be an integer in \[1, 10000\], got -5"):
        EnvConfig(max_actions=-5)
    with pytest.raises(ValueError, match=r"bank_size must be an integer in \[2, 100000\], got True"):
        EnvConfig(bank_size=True)
    with pytest.raises(ValueError, match=r"success must be a number in \[-100, 100\], got inf"):
        RewardConfig(success=float("inf"))


# ------------------------------------------------------------------------------ seeds: one bound
HUGE = "99999999999999999999"


def _seed_options():
    """``(command words, option)`` of every option of every command whose name holds 'seed'."""
    import re

    for words in cli.COMMANDS:
        for flag in sorted(set(re.findall(r"--[\w.-]*seed[\w.-]*", cli.help_text(words, columns=400)))):
            yield words, flag


def test_every_seed_option_has_the_one_bound(no_work, capsys):
    from autophoto.constants import MAX_SEED

    found = list(_seed_options())
    assert len(found) > 20
    for words, flag in found:
        value = f"0-{HUGE}" if flag == "--seeds" else HUGE
        err = _usage_error([*words, *REQUIRED.get(words, []), flag, value], capsys)
        assert f"[0, {MAX_SEED}]" in err, (words, flag, err)


@pytest.mark.parametrize("argv", [
    ["capture", "--seed", HUGE], ["scenes", "gallery", "--view-seed", HUGE], ["train", "--out", "x", "--seed", HUGE],
    ["evaluate", "--seed", "2147483648"], ["study", "serve", "--db", "s.sqlite", "--seed", HUGE],
    ["evaluate", "--family", "lofts", "--seeds", f"0-{HUGE}"], ["scenes", "gallery", "--seeds", "2147483648"],
    ["evaluate", "--split", f"lofts/{HUGE}"], ["ablate", "--out", "x", "--splits", "lofts/2000,2147483648"],
])
def test_a_seed_past_the_bound_is_refused_at_parse_time(argv, no_work, capsys):
    from autophoto.constants import MAX_SEED

    assert f"[0, {MAX_SEED}]" in _usage_error(argv, capsys)


def test_the_library_keeps_the_same_seed_bound():
    from autophoto.constants import MAX_SEED
    from autophoto.evaluation.protocol import start_states
    from autophoto.world.scenes import make_scene, parse_seeds

    for call in (lambda: make_scene("lofts", MAX_SEED + 1), lambda: parse_seeds(str(MAX_SEED + 1)),
                 lambda: start_states(("lofts", 2000), 1, seed=MAX_SEED + 1)):
        with pytest.raises(ValueError, match=rf"\[0, {MAX_SEED}\]"):
            call()


# ------------------------------------------------------------------------------ splits
@pytest.mark.parametrize("argv", [["evaluate", "--split", "apartments/nosuch"], ["study", "--split", "apartments/nosuch"],
                                  ["ablate", "--out", "x", "--splits", "apartments/nosuch"],
                                  ["evaluate", "--split", "castles/3"]])
def test_an_unknown_split_is_named_with_the_known_ones(argv, no_work, capsys):
    err = _usage_error(argv, capsys)
    assert f"unknown split {argv[-1]!r}; known: apartments/train" in err and "lofts/test" in err
    assert "bad seed list" not in err
    from autophoto.evaluation.protocol import scene_keys

    with pytest.raises(ValueError, match=f"unknown split {argv[-1]!r}"):
        scene_keys([argv[-1]])
    assert scene_keys(["lofts/2000-2001", "apartments/test"])[:3] == [("lofts", 2000), ("lofts", 2001),
                                                                     ("apartments", 1000)]


# ------------------------------------------------------------------------------ an SB3 zip bomb
GiB = 2**30


def _zip_bomb(path, declared=None, inflated=3 * GiB // 2):
    """An SB3-like zip whose ``policy.pth`` is ``inflated`` bytes of zeros deflated to ~1.5 MB
    (its header says ``declared``, default the truth), written by hand in seconds."""
    import struct
    import zlib

    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    piece = c.compress(bytes(16 << 20)) + c.flush(zlib.Z_FULL_FLUSH)  # self-contained: repeatable
    n = inflated // (16 << 20)
    data = piece * n + zlib.compressobj(9, zlib.DEFLATED, -15).flush()  # + the final empty block
    crc = 0
    for _ in range(n):
        crc = zlib.crc32(bytes(16 << 20), crc)
    size = inflated if declared is None else declared
    out, central = bytearray(), bytearray()
    for name, body, method, usize, crc_ in ((b"data", b"{}", 0, 2, zlib.crc32(b"{}")),
                                            (b"policy.pth", data, 8, size, crc)):
        central += struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, method, 0, 0, crc_, len(body), usize,
                               len(name), 0, 0, 0, 0, 0, len(out)) + name
        out += struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, method, 0, 0, crc_, len(body), usize, len(name), 0)
        out += name + body
    end = struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, 2, 2, len(central), len(out), 0)
    path.write_bytes(bytes(out + central + end))
    return path


def _peak_while(fn):
    """``(exception raised by fn, peak bytes allocated meanwhile)``."""
    import tracemalloc

    tracemalloc.start()
    try:
        with pytest.raises(Exception) as e:  # noqa: B017 - the caller checks which
            fn()
        return e.value, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_an_sb3_zip_whose_policy_inflates_past_the_cap_is_refused_before_inflating(tmp_path, capsys):
    import zipfile

    from autophoto.agents import network, ppo

    bomb = _zip_bomb(tmp_path / "bomb.zip")
    assert bomb.stat().st_size < 4 << 20 and zipfile.ZipFile(bomb).getinfo("policy.pth").file_size == 3 * GiB // 2
    err, peak = _peak_while(lambda: ppo.load_agent(bomb))
    assert isinstance(err, network.CheckpointError)
    assert f"{bomb}: its policy.pth inflates to 1,536 MiB, past the 256 MiB" in str(err)
    assert "nothing was inflated" in str(err) and peak < 16 << 20
    out = tmp_path / "back.pt"
    assert "past the 256 MiB" in _error(["agent", "import", "--zip", str(bomb), "--out", str(out)], capsys)
    assert not out.exists()


def test_an_sb3_zip_whose_header_lies_is_never_inflated_past_it(tmp_path):
    from autophoto.agents import network, ppo

    liar = _zip_bomb(tmp_path / "liar.zip", declared=1 << 20)  # says 1 MiB, inflates to 1.5 GiB
    err, peak = _peak_while(lambda: ppo.load_agent(liar))
    assert isinstance(err, network.CheckpointError) and str(liar) in str(err)
    assert peak < 32 << 20, peak


# ------------------------------------------------------------------------------ load errors
class _Payload:
    def __reduce__(self):
        return (print, ("never run",))


def _foreign_files(tmp_path):
    import torch

    pickled = tmp_path / "pickled.pt"
    torch.save({"format": "autophoto-ppo-checkpoint/1", "state_dict": _Payload()}, pickled)
    noise = tmp_path / "noise.pt"
    noise.write_bytes(b"\x00not a checkpoint" * 100)
    return pickled, noise


def test_no_load_error_passes_on_torchs_advice_to_unpickle(tmp_path):
    from autophoto.aesthetics.model import load_weights
    from autophoto.aesthetics.train import load_train_checkpoint
    from autophoto.agents import network, ppo
    from autophoto.agents.imitation import load_policy

    for f in _foreign_files(tmp_path):
        for loader in (ppo.load_agent, load_weights, load_policy, network.read_checkpoint, load_train_checkpoint):
            with pytest.raises((ValueError, RuntimeError)) as e:
                loader(f)
            msg = str(e.value)
            assert str(f) in msg, (loader, msg)  # names the file
            assert "weights_only" not in msg and "trust" not in msg and "\n" not in msg, (loader, msg)
    with pytest.raises(network.CheckpointError, match=r"holds the Python object \S*print, not only tensors"):
        network.read_checkpoint(tmp_path / "pickled.pt")


def test_init_from_errors_say_what_to_give(tmp_path, capsys):
    from autophoto.paths import shipped

    run = tmp_path / "run1"
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "latest.pt").write_bytes(b"x")
    out = ["train", "--out", str(tmp_path / "new"), "--init-from"]
    err = _error([*out, str(run)], capsys)
    assert f"--init-from {run} is a folder, give the checkpoint file" in err
    assert f"e.g. {run / 'checkpoints' / 'latest.pt'}" in err
    agent = shipped("agent")
    err = _error([*out, str(agent)], capsys)
    assert f"--init-from: {agent} is not an autophoto training checkpoint (an agent file" in err
    assert "delete" not in err and "a fine-tune starts from a training checkpoint of another run" in err
    for f in _foreign_files(tmp_path):
        err = _error([*out, str(f)], capsys)
        assert f"--init-from: cannot load {f}" in err and "weights_only" not in err and "delete" not in err
    assert not (tmp_path / "new").exists()


# ------------------------------------------------------------------------------ poses outside the scene
@pytest.fixture()
def no_bank(monkeypatch):
    """Resetting an environment (which builds its view bank) fails the test."""
    from autophoto.env.photo_env import AutoPhotoEnv

    monkeypatch.setattr(AutoPhotoEnv, "reset", lambda self, *a, **k: pytest.fail("a view bank was built"))


@pytest.mark.parametrize("pose", ["1000,1000,0", "-3,-3,90"])
def test_capture_from_a_pose_outside_the_scene_is_refused_before_the_bank(pose, tmp_path, no_bank, capsys):
    out, banks = tmp_path / "out", tmp_path / "banks"
    err = _error(["capture", "--family", "lofts", "--seed", "2003", "--pose", pose, "--out", str(out),
                  "--bank-cache", str(banks)], capsys)
    x, y, yaw = pose.split(",")
    assert f"start pose {x},{y},{yaw} is not navigable in lofts/2003 (its floor spans x 0 to" in err
    assert "pick another --pose" in err
    assert not out.exists() and not banks.exists()


def test_a_navigable_pose_is_kept():
    from autophoto.evaluation.capture import check_start_pose
    from autophoto.evaluation.protocol import start_states

    st = start_states(("lofts", 2003), 1)[0]
    assert check_start_pose("lofts", 2003, tuple(st["pose"])) == st["pose"]


# ------------------------------------------------------------------------------ results files
def _rec(i, scene="lofts/2000", **kw):
    family, seed = scene.split("/")
    return {"scene": scene, "family": family, "scene_seed": int(seed), "episode": i, "start_pose": [4.95, 6.7, 330],
            "final_pose": [6.95, 1.8, 240], "start_score": 1.9, "final_score": 3.4, "tau": 2.9, "success": True,
            "better_than_init": True, "steps": 17, "probes": 0, "collisions": 2, "forced_capture": False, **kw}


def _hostile(case: str) -> dict:
    res = {"config": {"scenes": [["lofts", 2000]], "env_kwargs": {}},
           "episodes": {"autophoto": [_rec(0), _rec(1)]}}
    second = res["episodes"]["autophoto"][1]
    if case == "episodes a list":
        res["episodes"] = [second]
    elif case == "start_pose 5":
        second["start_pose"] = 5
    elif case == "null episode":
        res["episodes"]["autophoto"][1] = None
    elif case == "scene not in the config":
        res["episodes"]["autophoto"][1] = _rec(1, "lofts/2001")
    elif case == "unknown family":
        res["config"]["scenes"] = [["castles", 2000]]
    elif case == "success 'yes'":
        second["success"] = "yes"
    elif case == "position '0'":
        second["start_pose"][0] = "0"
    elif case == "position true":
        second["final_pose"][1] = True
    elif case == "steps 1.5":
        second["steps"] = 1.5
    return res


HOSTILE = {
    "episodes a list": "episodes: must be an object {method: [episode records]}, got a list",
    "start_pose 5": "episode 1 of 'autophoto', start_pose: must be a list [x, y, yaw] of three numbers, got 5",
    "null episode": "episode 1 of 'autophoto': must be an episode record (an object), got None",
    "scene not in the config": "episode 1 of 'autophoto' is of scene lofts/2001, which its config.scenes does not list",
    "unknown family": "config.scenes: scene 0 has the unknown family 'castles'",
    "success 'yes'": "episode 1 of 'autophoto', success: must be true or false, got 'yes'",
    "position '0'": "episode 1 of 'autophoto', start_pose[0]: must be a number, got '0'",
    "position true": "episode 1 of 'autophoto', final_pose[1]: must be a number, got True",
    "steps 1.5": "episode 1 of 'autophoto', steps: must be an integer, got 1.5",
}


@pytest.fixture()
def no_results_work(monkeypatch):
    """What the results commands do once their file is read (pairing, grouping, simulating,
    rendering a study's photographs) fails the test."""
    from autophoto.cli import studyweb
    from autophoto.evaluation import breakdown, paired, study

    for mod, name in ((paired, "compare"), (breakdown, "breakdown"), (study, "preference_study"),
                      (studyweb.StudyInputs, "prepare")):
        monkeypatch.setattr(mod, name, lambda *a, name=name, **k: pytest.fail(f"{name} ran on a bad file"))


@pytest.mark.parametrize("command", ["compare", "breakdown", "study", "study serve"])
@pytest.mark.parametrize("case", list(HOSTILE))
def test_every_results_command_refuses_a_hostile_file_naming_the_place(command, case, tmp_path, no_results_work,
                                                                      capsys):
    import json

    f = tmp_path / "res.json"
    f.write_text(json.dumps(_hostile(case)))
    argv = {"compare": ["compare", str(f)], "breakdown": ["breakdown", "--results", str(f)],
            "study": ["study", "--results", str(f)],
            "study serve": ["study", "serve", "--results", str(f), "--db", str(tmp_path / "s.sqlite"), "--port", "0"]}
    err = _error(argv[command], capsys)
    assert f"error: {f}: {HOSTILE[case]}" in err and "give a file written by `autophoto evaluate --json`" in err
    assert not (tmp_path / "s.sqlite").exists()


def test_the_same_file_twice_is_not_a_comparison(tmp_path, no_results_work, capsys):
    import json

    f = tmp_path / "a.json"
    f.write_text(json.dumps(_hostile("none")))
    err = _error(["compare", str(f), str(tmp_path / ".." / tmp_path.name / "a.json")], capsys)
    assert "a.json is given twice (also as" in err and "give each results file once" in err


@pytest.mark.parametrize("pose", [[1e300, 1e300, 7], [-50.0, 2.0, 0], [4.95, 600.0, 0]])
def test_a_study_of_poses_outside_their_scenes_is_refused_before_any_photograph(pose, tmp_path, no_results_work,
                                                                               capsys):
    import json

    res = _hostile("none")
    res["episodes"]["autophoto"][1]["final_pose"] = pose
    f = tmp_path / "res.json"
    f.write_text(json.dumps(res))
    db = tmp_path / "s.sqlite"
    for argv in (["study", "serve", "--results", str(f), "--db", str(db), "--port", "0"],
                 ["study", "simulate", "--results", str(f), "--db", str(db)], ["study", "--results", str(f)]):
        err = _error(argv, capsys)
        assert f"{f}: episode 1 of 'autophoto': its final_pose " in err and "lies outside lofts/2000 (x 0 to" in err
        assert not db.exists()


def test_valid_results_files_validate(tmp_path, capsys):
    """The shipped Table II, the Table II regression fixture and a file `evaluate --json` writes now."""
    import json
    from pathlib import Path

    from autophoto._io import read_json_gz
    from autophoto.cards import load_results_file
    from autophoto.evaluation.protocol import shipped_table2_path
    from autophoto.evaluation.results import check_poses_in_scenes, check_results, read_results

    shipped = shipped_table2_path()
    res, _ = load_results_file(shipped)
    assert check_results(res, str(shipped)) is res and read_results(shipped) == read_json_gz(shipped)
    check_poses_in_scenes(res, list(res["episodes"]), str(shipped))
    read_results(Path(__file__).resolve().parents[1] / "fixtures" / "table2_regression.json", ["autophoto", "random"])
    out = tmp_path / "ev.json"
    assert cli.main(["evaluate", "--methods", "random,greedy", "--family", "lofts", "--seeds", "2000",
                     "--episodes-per-scene", "2", "--env.bank-size", "20", "--bank-cache", str(tmp_path / "banks"),
                     "--n-envs", "1", "--json", str(out)]) == 0
    written = read_results(out, ["random", "greedy", "greedy@actions"])
    assert written == json.loads(out.read_text())
    copy = tmp_path / "ev2.json"
    copy.write_text(out.read_text())
    capsys.readouterr()
    assert cli.main(["compare", str(out), str(copy), "--method", "greedy"]) == 0
    assert "| ev2 | 2 |" in capsys.readouterr().out
