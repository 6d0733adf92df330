"""ruff holds the rules the package keeps (pyproject.toml ``[tool.ruff.lint]``, what ``make lint``
runs): no module reaches into another module's private attributes (SLF001) and no loading path can
unpickle (TID251: pickle, cloudpickle and SB3's loaders are banned APIs, as is ``tqdm.auto`` outside
``autophoto._progress``). This file runs ruff as ``make lint`` does, checks that the configuration
still catches what it should, and checks the one rule ruff has no stable check for: a private name
imported from another module."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

import autophoto

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(autophoto.__file__).resolve().parent


def _ruff() -> str:
    exe = Path(sys.executable).with_name("ruff")
    if not exe.exists():
        pytest.fail(f"{exe} is missing: `make install` installs ruff (environment.txt)")
    return str(exe)


def test_ruff_passes():
    r = subprocess.run([_ruff(), "check", "--no-cache", "autophoto", "tests", "tools"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]


SNIPPET = """\
import pickle
from tqdm.auto import tqdm
from sb3_contrib import RecurrentPPO
class A:
    def __init__(self):
        self._mine = 1
    def mine(self):
        return self._mine
def f(env, path):
    env._obs.copy()
    env._start_idx = 0
    pickle.loads(b"")
    RecurrentPPO.load(path)
    return env.__class__, tqdm, pickle.dumps(1)
"""


def found(filename: str, source: str = SNIPPET) -> list[tuple[int, str]]:
    """``[(line, rule)]`` of the SLF001 / TID251 findings of ruff, with the project's
    configuration, in ``source`` as if it were the file ``filename`` of the repository."""
    r = subprocess.run([_ruff(), "check", "--no-cache", "--output-format", "json", "--stdin-filename", filename, "-"],
                       input=source, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode in (0, 1), r.stderr
    return sorted((d["location"]["row"], d["code"]) for d in json.loads(r.stdout) if d["code"] in ("SLF001", "TID251"))


def test_the_rules_catch_private_access_and_unpickling_in_the_package():
    assert found("autophoto/env/snippet.py") == [(2, "TID251"), (10, "SLF001"), (11, "SLF001"), (12, "TID251"),
                                                 (13, "TID251")]
    assert found("tools/snippet.py") == found("autophoto/env/snippet.py")
    assert found("tests/test_snippet.py") == []  # tests read privates and build the payloads they refuse


def private_imports(source: str) -> list[tuple[int, str]]:
    """``from M import _name`` lines: a private name taken from another module (ruff's PLC2701 is a
    preview rule, and it skips relative imports, which is how the package imports itself)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
    return out


def test_no_module_imports_another_modules_privates():
    found = {str(f.relative_to(PACKAGE)): private_imports(f.read_text()) for f in sorted(PACKAGE.rglob("*.py"))}
    found = {k: v for k, v in found.items() if v}
    assert not found, found
    assert private_imports("from .layout import _room_side_of, WALL_T\nimport os\n") == [(1, "_room_side_of")]
