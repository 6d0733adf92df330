"""Nothing is overwritten or half-written silently (issue 11, item 5): an existing aesthetic run,
the shipped cards, a reused capture folder, Ctrl-C and a killed run's temporaries, a resumed
evaluation."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import stale_temp_dir, stale_temp_name

import autophoto  # noqa: F401
from autophoto._io import mark_folder
from autophoto.cli import main

KEY = ("apartments", 1000)


def _dead_pid() -> int:
    """The id of a process that has exited."""
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _snapshot(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


# ------------------------------------------------------------------------------ aesthetics train
def _aes_cfg(**kw):
    from autophoto.aesthetics.train import TrainConfig

    return TrainConfig(**{**dict(preset="cpu", iterations=4, batch_pairs=2, warmup=1, threads=1), **kw})


def _old_run(out: Path) -> dict:
    mark_folder(out, "training run")  # a run autophoto made
    for name in ("checkpoint.pt", "train_log.csv", "aesthetic-cpu.pt", "aesthetic-cpu.json"):
        (out / name).write_bytes(b"the old run: " + name.encode())
    return _snapshot(out)


def test_aesthetics_train_refuses_an_existing_run_before_generating_data(tmp_path, monkeypatch, capsys):
    from autophoto.aesthetics import recipe

    old = _old_run(tmp_path / "run" / "ours")

    def no_data(*a, **k):
        raise AssertionError("the training sets were generated before the refusal")

    monkeypatch.setattr(recipe, "ensure_sets", no_data)
    assert main(["aesthetics", "train", "--out", str(tmp_path / "run"), "--mode", "full"]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path / "run" / "ours") in err and "--resume" in err and "--overwrite" in err
    assert _snapshot(tmp_path / "run" / "ours") == old
    # --resume needs the checkpoint, and --resume with --overwrite is ambiguous
    (tmp_path / "run" / "ours" / "checkpoint.pt").unlink()
    assert main(["aesthetics", "train", "--out", str(tmp_path / "run"), "--mode", "full", "--resume"]) == 2
    assert "no checkpoint.pt" in capsys.readouterr().err
    assert main(["aesthetics", "train", "--out", str(tmp_path / "run"), "--resume", "--overwrite"]) == 2
    assert "not both" in capsys.readouterr().err


def test_aesthetics_train_api_refuses_and_overwrite_replaces(tmp_path):
    from autophoto.aesthetics.train import RunExistsError, train

    out = tmp_path / "ours"
    old = _old_run(out)
    with pytest.raises(RunExistsError, match="--overwrite"):
        train(_aes_cfg(), object(), object(), out, progress=False)
    assert _snapshot(out) == old
    # overwrite deletes the old run first (nothing of it stays beside the new one), then trains
    train(_aes_cfg(), object(), object(), out, progress=False, overwrite=True, stop_after=0)
    assert sorted(p.name for p in out.iterdir()) == [".autophoto.json"]  # the mark stays


# ------------------------------------------------------------------------------ --record-cards
def _card_copy(folder: Path) -> Path:
    """A copy of the shipped imitation policy and its card in ``folder``; returns the policy path."""
    from autophoto.evaluation.methods import SHIPPED_IMITATION

    folder.mkdir(parents=True, exist_ok=True)
    for src in (SHIPPED_IMITATION, SHIPPED_IMITATION.with_suffix(".json")):
        shutil.copyfile(src, folder / src.name)
    return folder / SHIPPED_IMITATION.name


def _results(method: str, scenes, episodes: int, seed: int = 0) -> dict:
    from autophoto.evaluation import protocol as P

    blocks = {}
    for fam, s in scenes:
        blocks[(f"{fam}/{s}", method)] = [
            dict(scene=f"{fam}/{s}", family=fam, scene_seed=s, episode=i, start_pose=[2.0, 2.0, 0],
                 final_pose=[2.0, 2.0, 90], start_score=5.0, final_score=5.5, tau=5.2, success=True,
                 better_than_init=True, steps=3, probes=0, collisions=0, forced_capture=False,
                 trajectory=[[2.0, 2.0, 0], [2.0, 2.0, 90]]) for i in range(episodes)]
    cfg = dict(protocol=P.PROTOCOL, scenes=[list(k) for k in scenes], episodes_per_scene=episodes, seed=seed,
               budget_rule="moves", budget_limit=16, scorer_hash="x", bank_size=60, size=32, env_kwargs={},
               n_envs=1, methods={})
    return P._assemble(cfg, {}, blocks, [method], [f"{f}/{s}" for f, s in scenes])


STANDARD = ["--split", "apartments/test", "--split", "lofts/test", "--episodes-per-scene", "100"]


def test_record_cards_refuses_the_installed_package(tmp_path, monkeypatch, capsys):
    from autophoto.cli.evaluate import EvalOptions
    from autophoto.evaluation import protocol as P

    pkg = tmp_path / "site-packages" / "autophoto"
    policy = _card_copy(pkg / "weights")
    monkeypatch.setattr(P, "PACKAGE_DIR", pkg, raising=False)  # the copy stands for the installed package
    card = policy.with_suffix(".json")
    before = card.read_bytes()

    def no_run(*a, **k):
        raise AssertionError("the evaluation ran before the refusal")

    monkeypatch.setattr(EvalOptions, "evaluate", no_run)
    argv = ["evaluate", "--methods", "imitation", "--imitation", str(policy), "--record-cards", *STANDARD]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert str(card) in err and "--into-package" in err and "--imitation" in err
    assert card.read_bytes() == before
    # asked explicitly, the standard protocol is recorded into the shipped card
    scenes = P.scene_keys(["apartments/test", "lofts/test"])
    monkeypatch.setattr(EvalOptions, "evaluate", lambda *a, **k: _results("imitation", scenes, 100))
    assert main(argv + ["--into-package"]) == 0
    t2 = json.loads(card.read_text())["metrics"]["table2"]
    assert t2["imitation"]["all"]["n"] == 100 * len(scenes) and "--into-package" not in t2["command"]


def test_record_cards_refuses_another_protocol(tmp_path, monkeypatch, capsys):
    from autophoto.cli.evaluate import EvalOptions
    from autophoto.evaluation import protocol as P

    policy = _card_copy(tmp_path / "mine")
    card = policy.with_suffix(".json")
    before = card.read_bytes()
    assert P.standard_protocol(json.loads(before))["episodes_per_scene"] == 100  # the card's table2
    called = []
    monkeypatch.setattr(EvalOptions, "evaluate", lambda *a, **k: called.append(1) or _results("imitation", [KEY], 1))
    base = ["evaluate", "--methods", "imitation", "--imitation", str(policy), "--record-cards"]
    for extra, why in ((["--family", "apartments", "--seeds", "1000", "--episodes-per-scene", "1"], "1 scenes"),
                       (["--split", "apartments/test", "--split", "lofts/test", "--episodes-per-scene", "20"],
                        "episodes_per_scene 20"),
                       (STANDARD + ["--seed", "3"], "seed 3")):
        assert main(base + extra) == 2
        err = capsys.readouterr().err
        assert "--record-nonstandard" in err and why in err and str(card) in err
    assert not called and card.read_bytes() == before
    # asked explicitly, a one-scene run is recorded (into the user's own card)
    assert main(base + ["--family", "apartments", "--seeds", "1000", "--episodes-per-scene", "1",
                        "--record-nonstandard"]) == 0
    assert json.loads(card.read_text())["metrics"]["table2"]["imitation"]["all"]["n"] == 1


def test_study_record_card_follows_the_same_rules(tmp_path, capsys):
    from autophoto.evaluation import protocol as P

    policy = _card_copy(tmp_path / "mine")
    card = policy.with_suffix(".json")
    before = card.read_bytes()
    P.save_results(_results("imitation", [KEY, ("lofts", 2000)], 4), tmp_path / "res.json")
    argv = ["study", "--method", "imitation", "--results", str(tmp_path / "res.json"), "--photos", "4",
            "--participants", "3", "--imitation", str(policy), "--record-card"]
    assert main(argv) == 2
    assert "--record-nonstandard" in capsys.readouterr().err and card.read_bytes() == before
    assert main(argv + ["--record-nonstandard"]) == 0
    assert "preference_study" in json.loads(card.read_text())["metrics"]


# ------------------------------------------------------------------------------ capture
class _ScriptedAgent:
    """Turns left 10 twice, moves forward, then captures (the PPOAgent ``act`` API)."""

    name = "scripted"

    def act(self, obs, state, episode_start):
        k = 0 if episode_start[0] else state + 1
        return np.array([[5, 5, 0, 3][min(k, 3)]]), k


def _capture(scorer, out, tmp_path, **kw):
    from autophoto.viz.capture import capture

    return capture(*KEY, out=out, agent=_ScriptedAgent(), scorer=scorer, bank_cache=tmp_path / "banks",
                   bank_size=60, size=32, photo_size=48, html=False, **kw)


@pytest.mark.slow
def test_capture_replaces_the_whole_set_or_nothing(scorer, tmp_path, monkeypatch):
    from autophoto.viz import figures

    out = tmp_path / "cap"
    _capture(scorer, out, tmp_path)
    old = _snapshot(out)
    video = {"episode.mp4"} if "episode.mp4" in old else {"episode.gif"}
    assert {".autophoto.json", "initial.png", "captured.png", "filmstrip.png", "topdown.png",
            "result.json"} | video == set(old)
    # a killed run's staging folder (dead process) is reclaimed by the next run
    left = stale_temp_dir(tmp_path, "staging", "cap")
    real_save = figures.save_figure

    def interrupted(*a, **k):  # Ctrl-C after the two photographs were written
        raise KeyboardInterrupt

    monkeypatch.setattr(figures, "save_figure", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _capture(scorer, out, tmp_path, start=1)
    assert _snapshot(out) == old  # the old complete set, untouched
    assert not left.exists()
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".autophoto-")]
    monkeypatch.setattr(figures, "save_figure", real_save)
    res = _capture(scorer, out, tmp_path, start=1)
    new = _snapshot(out)
    assert set(new) == set(old) and new["initial.png"] != old["initial.png"]
    assert json.loads(new["result.json"])["start"] == res["start"] != json.loads(old["result.json"])["start"]
    assert res["files"]["initial"] == str(out / "initial.png")


def test_capture_refuses_a_folder_with_other_files(scorer, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="notes.txt"):
        _capture(scorer, out, tmp_path)
    assert _snapshot(out) == {"notes.txt": b"mine"}


# ------------------------------------------------------------------------------ Ctrl-C, leftovers
def test_ctrl_c_prints_one_line_and_exits_130(monkeypatch, capsys):
    from autophoto import cli

    def interrupted(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli.command_class(("scenes", "info")), "run", interrupted)
    try:
        rc = main(["scenes", "info"])
    except KeyboardInterrupt:
        pytest.fail("KeyboardInterrupt escaped autophoto.cli.main")
    finally:  # main ignores further Ctrl-Cs as it winds down; give pytest its own back
        signal.signal(signal.SIGINT, signal.default_int_handler)
    err = capsys.readouterr().err
    assert rc == 130 and [line for line in err.splitlines() if line.strip()] == ["autophoto: interrupted"]


def test_a_ctrl_c_an_extension_turns_into_an_error_is_still_an_interrupt(monkeypatch, capsys):
    """A SIGINT landing inside ``import mujoco`` (the first render) came back as ImportError
    "initialization failed", and the CLI reported a broken OpenGL install (seen in CI)."""
    from autophoto import cli
    from autophoto.errors import GLBackendError  # what autophoto.world._mujoco.import_mujoco raises

    def extension_import(self):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1)  # the handler runs here
        except KeyboardInterrupt:
            raise GLBackendError("MuJoCo could not set up OpenGL ... (ImportError: initialization failed)") from None
        pytest.fail("SIGINT did not reach the command")

    monkeypatch.setattr(cli.command_class(("scenes", "info")), "run", extension_import)
    # as from a terminal: pytest started as a background job has SIGINT ignored, and main rightly
    # leaves an ignored SIGINT alone (the conftest fixture puts the original back afterwards)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        rc = main(["scenes", "info"])
    finally:  # main ignores further Ctrl-Cs as it winds down; give pytest its own back
        signal.signal(signal.SIGINT, signal.default_int_handler)
    err = capsys.readouterr().err
    assert rc == 130 and [line for line in err.splitlines() if line.strip()] == ["autophoto: interrupted"]

    def plain_error(self):  # without a SIGINT the same error is reported as itself
        raise GLBackendError("MuJoCo could not set up OpenGL")

    monkeypatch.setattr(cli.command_class(("scenes", "info")), "run", plain_error)
    assert main(["scenes", "info"]) == 2 and "could not set up OpenGL" in capsys.readouterr().err


@pytest.mark.slow
def test_sigint_of_a_data_run_then_the_next_run_reclaims_its_folder(tmp_path):
    """A real SIGINT in the middle of `autophoto data ava-like`: one line, exit 130; the next run
    deletes the half-built set the (now dead) process left."""
    out = tmp_path / "ava"
    p = subprocess.Popen([sys.executable, "-m", "autophoto.cli", "data", "ava-like", "--out", str(out), "--n", "400",
                          "--size", "32", "--max-scenes", "1"], stderr=subprocess.PIPE, stdout=subprocess.PIPE,
                         # as from a terminal: a shell's background job would have SIGINT ignored
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    err, t0 = b"", time.monotonic()
    while b"ava-like" not in err and time.monotonic() - t0 < 60 and p.poll() is None:
        err += os.read(p.stderr.fileno(), 4096)
    assert p.poll() is None, "the run ended before it could be interrupted"
    p.send_signal(signal.SIGINT)
    _, rest = p.communicate(timeout=60)
    err = (err + rest).decode()
    assert p.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert [line for line in err.splitlines() if line.startswith("autophoto")] == ["autophoto: interrupted"]
    stale_temp_dir(tmp_path, "building", "ava")  # and one a SIGKILLed run left
    from autophoto.aesthetics.datagen import make_ava_like

    make_ava_like(out, 2, size=32, max_scenes=1, progress=False)
    assert sorted(q.name for q in tmp_path.iterdir()) == ["ava"]


def test_reclaim_stale_deletes_only_dead_runs_marked_temporaries(tmp_path):
    from autophoto._io import owner, reclaim_stale, temp_name

    dead_dirs = [stale_temp_dir(tmp_path, k, t).name for k, t in (("building", "set"), ("old", "set"),
                                                                   ("staging", "cap"))]
    reused = stale_temp_dir(tmp_path, "staging", "cap2", reused=True).name  # its pid is another process's now
    dead_files = [stale_temp_name("tmp", "meta.json"), stale_temp_name("tmp", "bank.npz", reused=True)]
    live_dir = temp_name("building", "set")  # this (live) process's own
    (tmp_path / live_dir).mkdir()
    mark = json.dumps({"made_by": "autophoto", **owner()})
    (tmp_path / live_dir / ".autophoto.json").write_text(mark)
    forged = stale_temp_name("building", "x")  # our name, but no owner record inside: not ours
    (tmp_path / forged).mkdir()
    (tmp_path / forged / "keep").write_text("x")
    keep = [live_dir, temp_name("tmp", "card.json"), forged, "notes.txt", ".hidden", "run.building-1",
            *THEIRS]
    for f in dead_files + keep[1:2] + ["notes.txt", ".hidden", "run.building-1"]:
        (tmp_path / f).write_text("x")
    _make_theirs(tmp_path)
    assert sorted(p.name for p in reclaim_stale(tmp_path, target="cap")) == [dead_dirs[2]]  # that target's only
    removed = reclaim_stale(tmp_path)
    assert sorted(p.name for p in removed) == sorted(dead_dirs[:2] + [reused] + dead_files)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(keep)
    assert reclaim_stale(tmp_path / "missing") == []


# the names of other programs' files that the stale-file sweep of earlier versions deleted
THEIRS = (".mozilla.old-99999", ".notes.old-20240101", ".thesis.backup01.tmp", ".bashrc.old-20240101",
          ".project.old-31999", ".x.old-20240101", ".vimrc", ".gitconfig", ".bash_history", ".profile",
          ".Xauthority", ".lesshst", ".viminfo.tmp", ".zsh_history.old-1", ".ssh", ".cache.building-2",
          ".config.staging-3", ".python_history", ".wget-hsts", ".draft.abcdefgh.tmp", ".bank.npz.abcdefgh.tmp.npz")


def _make_theirs(folder: Path) -> dict:
    """Create :data:`THEIRS` in ``folder`` (old, and the folders with a file inside); returns a snapshot."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in THEIRS:
        p = folder / name
        if name in (".mozilla.old-99999", ".project.old-31999", ".ssh"):
            p.mkdir(exist_ok=True)
            (p / "prefs.js").write_text("the user's")
        else:
            p.write_text("the user's")
        os.utime(p, (time.time() - 7200,) * 2)
    return {p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else None) for p in folder.rglob("*")
            if p.relative_to(folder).parts[0] in THEIRS}


def test_aesthetics_train_reclaims_a_killed_checkpoint_write(tmp_path):
    from autophoto.aesthetics.train import train

    out = tmp_path / "ours"
    mark_folder(out, "training run")
    left = out / stale_temp_name("tmp", "checkpoint.pt")
    left.write_bytes(b"half a checkpoint")
    train(_aes_cfg(), object(), object(), out, progress=False, stop_after=0)
    assert not left.exists()


# ------------------------------------------------------------------------------ resumed evaluation
MOVES = (5, 6, 0, 1, 2, 4, 7, 8)


class NeighbourStep:
    """A learned-agent stand-in: from each start every sub-env takes another move in ONE batched
    step, then all capture; the episode kept is sub-env (k mod n)'s. Its final views are views
    Greedy scores too, in batches of another size."""

    def __init__(self, fail: bool = False):
        self.fail = fail

    def run_vec(self, vec, starts):
        if self.fail:
            raise InterruptedError("interrupted")
        n, out = vec.num_envs, []
        for k, st in enumerate(starts):
            for env in vec.envs:
                env.start_states, env._start_idx = [st], 0
                env.reset()
            vec.step(np.array([MOVES[(k + i) % len(MOVES)] for i in range(n)]))
            _, _, _, infos = vec.step(np.full(n, 3))
            info = dict(infos[k % n])
            info.pop("terminal_observation", None)
            out.append(info)
        return out


@pytest.mark.slow
def test_resumed_evaluation_is_byte_identical(scorer, tmp_path):
    from autophoto.agents.baselines import make_baseline
    from autophoto.evaluation import protocol as P

    kw = dict(config=P.eval_config([KEY], bank_size=60, size=64, episodes_per_scene=2, n_envs=3), scorer=scorer,
              bank_cache=tmp_path, progress=False)
    full = P.dumps_results(P.evaluate({"greedy": make_baseline("greedy"), "autophoto": NeighbourStep()}, **kw))
    ck = tmp_path / "ck.json"
    with pytest.raises(InterruptedError):  # after Greedy's episodes were checkpointed
        P.evaluate({"greedy": make_baseline("greedy"), "autophoto": NeighbourStep(fail=True)}, checkpoint=ck, **kw)
    assert json.loads(ck.read_text())["completed"] == [["apartments/1000", "greedy"]]
    resumed = P.evaluate({"greedy": make_baseline("greedy"), "autophoto": NeighbourStep()}, checkpoint=ck, **kw)
    assert P.dumps_results(resumed) == full
    # a checkpoint of batch-scored blocks (written before views were scored one by one) is not mixed in
    old = json.loads(ck.read_text())
    del old["config"]["scoring"]
    ck.write_text(json.dumps(old))
    with pytest.raises(ValueError, match="scoring"):
        P.evaluate({"greedy": make_baseline("greedy")}, checkpoint=ck, **kw)


def test_per_view_scorer_does_not_depend_on_the_batch(scorer):
    from autophoto.evaluation.protocol import PerViewScorer

    rng = np.random.default_rng(0)
    views = [rng.integers(0, 256, (64, 64, 3), dtype=np.uint8) for _ in range(7)]
    pv = PerViewScorer(scorer)
    s7, f7 = pv.score_and_features(views)
    s3, f3 = pv.score_and_features(views[2:5])
    one = [scorer.score_and_features([v]) for v in views]
    assert np.array_equal(s7, np.concatenate([s for s, _ in one])) and np.array_equal(s3, s7[2:5])
    assert np.array_equal(f7, np.concatenate([f for _, f in one])) and np.array_equal(f3, f7[2:5])
    assert s7.dtype == np.float32 and f7.shape == (7, scorer.model.feature_dim("multi"))
    assert pv.hash == scorer.hash and pv.score is not None
    s1, _ = pv.score_and_features(views[0])
    assert s1.shape == (1,)
