"""Nothing of the user's is touched: every command, run from a home folder full of other programs'
files, deletes only what autophoto made and marked (its temporaries of killed runs), and a folder
that holds the user's files is never taken for a run.

The names below are those an earlier stale-file sweep deleted (``.mozilla.old-99999/prefs.js``,
``.notes.old-20240101``, an old ``.thesis.backup01.tmp``, ``.bashrc.old-20240101``,
``.project.old-31999/``, ``.x.old-20240101``) and a dozen more ordinary dotfiles; each command runs
as a user would, ``cd ~ && autophoto ... --out NAME``, in a temporary HOME."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import stale_temp_dir, stale_temp_name

from autophoto._io import MARK_FILE
from autophoto.cli import main

# the sweep of earlier versions deleted these; the rest are ordinary dotfiles of a home folder
SWEPT = (".mozilla.old-99999", ".notes.old-20240101", ".thesis.backup01.tmp", ".bashrc.old-20240101",
         ".project.old-31999", ".x.old-20240101")
ORDINARY = (".vimrc", ".gitconfig", ".bash_history", ".profile", ".Xauthority", ".lesshst", ".viminfo.tmp",
            ".zsh_history.old-1", ".ssh", ".cache.building-2", ".config.staging-3", ".python_history",
            ".draft.abcdefgh.tmp", ".bank.npz.abcdefgh.tmp.npz", ".photos.staging-1", ".set.old-12")
THEIRS = SWEPT + ORDINARY
FOLDERS = {".mozilla.old-99999": "prefs.js", ".project.old-31999": "notes.md", ".ssh": "id_ed25519"}


def make_theirs(folder: Path) -> dict:
    """Create :data:`THEIRS` in ``folder``, two hours old; returns their snapshot."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in THEIRS:
        p = folder / name
        if name in FOLDERS:
            p.mkdir(exist_ok=True)
            (p / FOLDERS[name]).write_text(f"the user's {name}")
        else:
            p.write_text(f"the user's {name}")
        os.utime(p, (time.time() - 7200,) * 2)
    return snapshot_theirs(folder)


def snapshot_theirs(folder: Path) -> dict:
    out = {}
    for name in THEIRS:
        p = folder / name
        if p.is_dir():
            out[name] = {q.name: q.read_bytes() for q in p.iterdir()}
        elif p.is_file():
            out[name] = p.read_bytes()
    return out


def _env(home: Path) -> dict:
    return {**os.environ, "HOME": str(home), "AUTOPHOTO_QUICK": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _run(home: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "autophoto.cli", *args], cwd=home, env=_env(home),
                          capture_output=True, text=True, timeout=timeout)


def _run_until(home: Path, marker: Path, *args: str, timeout: float = 400) -> str:
    """Run a long command until ``marker`` appears (its run folder is prepared by then), then Ctrl-C it."""
    p = subprocess.Popen([sys.executable, "-m", "autophoto.cli", *args], cwd=home, env=_env(home),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.monotonic()
    while not marker.exists() and p.poll() is None and time.monotonic() - t0 < timeout:
        time.sleep(0.2)
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    assert marker.exists(), f"{marker} never appeared: {err[-2000:]}"
    return err


@pytest.mark.slow
def test_no_command_deletes_the_users_files_and_each_reclaims_its_own(tmp_path):
    home = tmp_path / "home"
    folders = {name: home / name for name in ("", "t", "t2", "ck")}
    before = {k: make_theirs(f) for k, f in folders.items()}
    # what killed autophoto runs left: each command reclaims those of its own outputs
    own = [stale_temp_dir(home / "t", "staging", "photos"), stale_temp_dir(home / "t2", "building", "set"),
           home / "ck" / stale_temp_name("tmp", "ck.moves.json")]
    own[-1].write_text("half a checkpoint")
    reused = stale_temp_dir(home / "t", "staging", "photos", reused=True)  # its pid is another process's now
    small = ("--env.bank-size", "20")

    r = _run(home, "capture", "--family", "lofts", "--seed", "2003", "--out", "t/photos", "--photo-size", "48",
             "--no-html", "--no-video", *small, "--env.max-actions", "3")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (home / "t" / "photos" / MARK_FILE).is_file()
    r = _run(home, "capture", "--family", "lofts", "--seed", "2003", "--out", "photos", "--photo-size", "48",
             "--no-html", "--no-video", *small, "--env.max-actions", "3")  # cd ~ && autophoto capture --out photos
    assert r.returncode == 0, r.stderr[-2000:]
    r = _run(home, "data", "ava-like", "--out", "t2/set", "--n", "3", "--max-scenes", "1", "--size", "32", "--quiet")
    assert r.returncode == 0, r.stderr[-2000:]
    r = _run(home, "evaluate", "--methods", "random", "--family", "apartments", "--seeds", "1000",
             "--episodes-per-scene", "1", "--checkpoint", "ck/ck", *small)
    assert r.returncode == 0, r.stderr[-2000:]
    _run_until(home, home / "t" / "run" / "config.json", "train", "--preset", "cpu", "--out", "t/run", *small)
    _run_until(home, home / "t" / "grid" / "ablate.json", "ablate", "--out", "t/grid", "--only", "full",
               "--spread-seed", "None", "--agent.env.bank-size", "20")

    for k, f in folders.items():
        assert snapshot_theirs(f) == before[k], f"a file of the user's in {f} changed or went"
    for p in own:
        assert not p.exists(), f"a killed run's own temporary {p.name} was not reclaimed"
    assert not reused.exists()  # a reused pid is not its writer
    for out in ("t/photos", "photos", "t2/set", "t/run", "t/grid"):
        assert (home / out / MARK_FILE).is_file(), f"{out} is not marked as autophoto's"


def test_a_folder_of_the_users_is_refused_by_every_command_and_left_as_it_was(tmp_path, capsys):
    """A non-empty folder autophoto did not mark is not a run, a capture set or a data set: every
    command refuses it naming what is there, before any work, and changes nothing in it."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "config.json").write_text('{"my": "own settings"}')
    (mine / "results.csv").write_text("a,b\n")
    snap = {p.name: p.read_bytes() for p in mine.iterdir()}
    commands = [
        ["train", "--preset", "cpu", "--out", str(mine)],
        ["train", "--preset", "cpu", "--out", str(mine), "--overwrite"],
        ["train", "--preset", "cpu", "--out", str(mine), "--resume"],
        ["imitation", "train", "--preset", "cpu", "--out", str(mine)],
        ["ablate", "--out", str(mine)],
        ["ablate", "--out", str(mine), "--overwrite"],
        ["aesthetics", "ablate-loss", "--preset", "cpu", "--out", str(mine)],
        ["capture", "--out", str(mine)],
        ["data", "ava-like", "--out", str(mine), "--n", "3", "--quiet"],
        ["data", "ava-like", "--out", str(mine), "--n", "3", "--quiet", "--overwrite"],
        ["reproduce", "--root", str(mine)],
    ]
    for argv in commands:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "did not make" in err and "config.json" in err, (argv, err)
        assert "Traceback" not in err
        assert {p.name: p.read_bytes() for p in mine.iterdir()} == snap, argv
    # aesthetics train's run folders are OUT/ours and OUT/ven
    (mine / "ours").mkdir()
    (mine / "ours" / "train_log.csv").write_text("mine")
    assert main(["aesthetics", "train", "--preset", "cpu", "--out", str(mine), "--mode", "full"]) == 2
    assert "train_log.csv" in capsys.readouterr().err
    assert (mine / "ours" / "train_log.csv").read_text() == "mine"


def test_an_evaluation_checkpoint_of_the_users_is_not_touched(tmp_path, capsys):
    (tmp_path / "ck.moves.json").write_text('{"mine": true}')  # --checkpoint ck writes ck.<budget rule>.json
    (tmp_path / ".x.old-20240101").write_text("mine")
    assert main(["evaluate", "--methods", "random", "--family", "apartments", "--seeds", "1000",
                 "--episodes-per-scene", "1", "--checkpoint", str(tmp_path / "ck"), "--env.bank-size", "20"]) == 2
    err = capsys.readouterr().err
    assert "is not an evaluation checkpoint" in err and "not touched" in err and "delete" not in err
    assert (tmp_path / "ck.moves.json").read_text() == '{"mine": true}' and (tmp_path / ".x.old-20240101").exists()
    (tmp_path / "dir.moves.json").mkdir()
    assert main(["evaluate", "--methods", "random", "--family", "apartments", "--seeds", "1000",
                 "--checkpoint", str(tmp_path / "dir")]) == 2
    assert "is a folder" in capsys.readouterr().err


def test_resume_of_a_grid_that_is_not_there_is_refused(tmp_path, capsys):
    for argv in (["ablate", "--out", str(tmp_path / "nosuch"), "--resume"],
                 ["aesthetics", "ablate-loss", "--preset", "cpu", "--out", str(tmp_path / "nosuch"), "--resume"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "no such folder" in err and "drop --resume" in err, err
        assert not (tmp_path / "nosuch").exists()


def test_a_capture_set_of_an_earlier_autophoto_is_still_replaced_but_a_lookalike_is_not(tmp_path):
    import json as _json

    from autophoto._io import is_marked
    from autophoto.evaluation.capture import _staging

    old = tmp_path / "demo"
    old.mkdir()
    (old / "initial.png").write_bytes(b"png")
    (old / "result.json").write_text(_json.dumps({k: 0 for k in ("scene", "agent", "start", "captured", "tau",
                                                                 "trajectory", "files")}))
    stage = _staging(old)  # an unmarked set made before sets were marked: known by its result.json
    assert is_marked(old) and stage.parent == tmp_path
    lookalike = tmp_path / "mine"
    lookalike.mkdir()
    (lookalike / "initial.png").write_bytes(b"my photo")
    (lookalike / "result.json").write_text('{"grade": "A"}')
    with pytest.raises(ValueError, match="did not make"):
        _staging(lookalike)
    assert not is_marked(lookalike) and sorted(p.name for p in lookalike.iterdir()) == ["initial.png", "result.json"]
