"""The two kinds of failure (issue 28): an error the user can cause is an :class:`AutoPhotoError`,
which ``autophoto`` reports in one line (exit 2); anything else is a bug, shown with its traceback
and how to report it (exit 1)."""

from __future__ import annotations

import ast
import inspect
import pickle
import re
from pathlib import Path

import pytest

from autophoto import cli, errors
from autophoto.errors import AutoPhotoError

PKG = Path(errors.__file__).resolve().parent

#: exceptions defined outside errors.py on purpose: internal signals that never reach a user
INTERNAL = {("env/workers.py", "WorkerDied")}


def _classes():
    return [c for _, c in inspect.getmembers(errors, inspect.isclass)
            if issubclass(c, BaseException) and c.__module__ == errors.__name__]


def test_every_library_error_is_an_autophoto_error_and_keeps_its_builtin():
    assert {c.__name__ for c in _classes()} >= {"InputError", "MissingFileError", "OutputExistsError", "OperationError",
                                                "SettingError", "StudyError", "StageError", "CheckpointError"}
    for c in _classes():
        assert issubclass(c, AutoPhotoError), c
    assert issubclass(errors.InputError, ValueError) and issubclass(errors.SettingError, ValueError)
    assert issubclass(errors.MissingFileError, FileNotFoundError)
    assert issubclass(errors.OutputExistsError, FileExistsError)
    assert issubclass(errors.InputTypeError, TypeError)
    assert issubclass(errors.OperationError, RuntimeError) and issubclass(errors.CheckpointError, RuntimeError)
    assert issubclass(errors.RunConfigError, ValueError)
    # re-exported where they were defined before
    from autophoto.env.settings import SettingError
    from autophoto.evaluation.studyweb.store import StudyError
    from autophoto.reproduce import StageError

    assert (SettingError, StudyError, StageError) == (errors.SettingError, errors.StudyError, errors.StageError)


@pytest.mark.parametrize("make", [lambda: errors.InputError("x: bad"), lambda: errors.MissingFileError("x: no such"),
                                  lambda: errors.StudyError(403, "full"), lambda: errors.OutputExistsError("x exists")])
def test_errors_cross_processes(make):
    """Worker processes send errors through pickle: each comes back the same type and message."""
    e = make()
    back = pickle.loads(pickle.dumps(e))
    assert type(back) is type(e) and str(back) == str(e)
    assert getattr(back, "status", None) == getattr(e, "status", None)


def test_no_exception_class_outside_errors_py():
    """A new error class goes into errors.py (under AutoPhotoError), not into the module raising it."""
    found = []
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG).as_posix()
        if rel == "errors.py":
            continue
        text = path.read_text(encoding="utf-8")
        if not re.search(r"^\s*class \w+\(.*(Error|Exception)", text, re.M):
            continue
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ClassDef) and any(
                    (isinstance(b, ast.Name) and (b.id.endswith(("Error", "Exception")) or b.id == "Exception"))
                    or (isinstance(b, ast.Attribute) and b.attr.endswith("Error")) for b in node.bases):
                if (rel, node.name) not in INTERNAL:
                    found.append(f"{rel}: class {node.name}")
    assert not found, found


def test_a_python_user_gets_the_typed_error_for_a_bad_setting():
    from autophoto.env.config import EnvConfig

    with pytest.raises(AutoPhotoError, match="tau_k"):
        EnvConfig(tau_k=-1)
    with pytest.raises(ValueError):  # and callers that catch the built-in still do
        EnvConfig(tau_k=-1)


# -- the CLI -------------------------------------------------------------------------------------
TINY_EVALUATE = ["evaluate", "--methods", "random", "--family", "lofts", "--seeds", "2001",
                 "--episodes-per-scene", "1", "--n-envs", "1"]


@pytest.fixture(autouse=True)
def _no_aesthetic_model(monkeypatch):
    """evaluate's scorer, a stand-in: the failures below are injected before any view is scored."""
    import types

    from autophoto.env import photo_env

    monkeypatch.setattr(photo_env, "default_scorer", lambda *a, **k: types.SimpleNamespace(hash="stand-in"))


def test_an_internal_bug_surfaces_with_its_traceback(monkeypatch, capsys):
    """A KeyError deep in evaluate is not a user error: its traceback, the line saying how to
    report it, and exit 1 (not the usage error's 2)."""
    from autophoto import __version__
    from autophoto.evaluation import protocol

    def bug(*args, **kwargs):
        raise KeyError("an injected bug")

    monkeypatch.setattr(protocol, "start_states", bug)
    rc = cli.main(TINY_EVALUATE)
    err = capsys.readouterr().err
    assert rc == 1
    assert "Traceback (most recent call last)" in err
    assert "in evaluate" in err and "KeyError: 'an injected bug'" in err
    assert err.rstrip().splitlines()[-1] == cli.internal_error_line()
    assert f"a bug in autophoto {__version__}" in err and "report it" in err
    assert "autophoto: error:" not in err


def test_an_internal_runtime_error_is_a_bug_too(monkeypatch, capsys):
    """The built-ins that used to be one line (ValueError, RuntimeError) are bugs unless typed."""
    from autophoto.evaluation import protocol

    def bug(*args, **kwargs):
        raise ValueError("not a user's mistake")

    monkeypatch.setattr(protocol, "start_states", bug)
    assert cli.main(TINY_EVALUATE) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "ValueError: not a user's mistake" in err


def test_a_bad_setting_the_library_refuses_is_one_line(capsys):
    """A setting the library refuses (the protocol runs in mode 'eval'): one line, exit 2."""
    assert cli.main([*TINY_EVALUATE, "--env.mode", "eval"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("autophoto: error: ") and "mode" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_bad_tau_k_is_a_usage_error_without_traceback(capsys):
    """``--env.tau-k -1`` is refused while the options are parsed, by EnvConfig's own check: one line, exit 2."""
    assert cli.main([*TINY_EVALUATE, "--env.tau-k", "-1"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert err.startswith("autophoto: error: ") and "tau_k must be an integer in [1, 100000], got -1" in err


def test_a_user_error_raised_anywhere_is_one_line(monkeypatch, capsys):
    """Whatever raises it, an AutoPhotoError (here a missing file deep in evaluate) is one line, exit 2."""
    from autophoto.evaluation import protocol

    def missing(*args, **kwargs):
        raise errors.MissingFileError("scene.json: no such file; make it with `autophoto scenes ...`")

    monkeypatch.setattr(protocol, "start_states", missing)
    assert cli.main(TINY_EVALUATE) == 2
    err = capsys.readouterr().err  # after the progress bar
    assert "Traceback" not in err and err.count("autophoto: error:") == 1
    assert err.splitlines()[-1] == "autophoto: error: scene.json: no such file; make it with `autophoto scenes ...`"


def test_an_os_error_is_one_line(monkeypatch, capsys):
    """An error of the OS (a disk full, a permission denied) is not a bug: one line, exit 2."""
    import errno
    import os

    from autophoto.evaluation import protocol

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "/tmp/out.json")

    monkeypatch.setattr(protocol, "start_states", full)
    assert cli.main(TINY_EVALUATE) == 2
    err = capsys.readouterr().err  # after the progress bar
    assert "Traceback" not in err and err.count("autophoto: error:") == 1
    assert err.splitlines()[-1] == f"autophoto: error: /tmp/out.json: {os.strerror(errno.ENOSPC)}"


# -- readers of a user's file: what they hit is the typed error, naming the file ---------------------
def test_corrupt_run_files_are_typed_errors(tmp_path):
    import gzip
    import json

    import numpy as np

    from autophoto._io import read_json_gz
    from autophoto.agents import ppo
    from autophoto.env.threshold import BANK_FORMAT, ViewBank

    ck = tmp_path / "checkpoints"
    ck.mkdir()
    (ck / "state.json").write_bytes(b"\xff\xfe not text")
    with pytest.raises(errors.CheckpointError, match="state.json"):
        ppo._saved_state(ck)
    gz = tmp_path / "t2.json.gz"
    gz.write_bytes(gzip.compress(b"{}" * 100)[:12] + bytes(range(40)))
    with pytest.raises(errors.InputError, match="t2.json.gz"):
        read_json_gz(gz)
    with pytest.raises(errors.MissingFileError):
        read_json_gz(tmp_path / "none.json.gz")
    bank = tmp_path / "bank.npz"  # a bank whose record lacks the scene
    np.savez(bank, meta=np.array(json.dumps({"format": BANK_FORMAT})), poses=np.zeros((1, 3)), scores=np.zeros(1))
    with pytest.raises(errors.InputError, match="bank.npz"):
        ViewBank.load(bank)
