"""tools/mutants.py (`make mutants`): every mutant applies to today's tree and names real tests."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def mutants():
    spec = importlib.util.spec_from_file_location("mutants_tool", ROOT / "tools" / "mutants.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    yield mod
    sys.modules.pop(spec.name, None)


def test_every_mutant_applies_exactly_once_and_names_real_tests(mutants):
    names = [m.name for m in mutants.MUTANTS]
    assert len(names) == len(set(names)) and len(names) >= 30
    for m in mutants.MUTANTS:
        text = (ROOT / m.file).read_text()
        assert text.count(m.old) == 1, (m.name, m.file, m.old)
        assert m.new != m.old and m.tests and m.what, m.name
        for t in m.tests:
            file, _, func = t.partition("::")
            assert re.search(rf"^def {re.escape(func)}\(", (ROOT / file).read_text(), flags=re.M), (m.name, t)


def test_apply_refuses_text_that_is_not_there_exactly_once(mutants, tmp_path):
    (tmp_path / "a.py").write_text("x = 1\nx = 1\ny = 2\n")
    ok = mutants.Mutant("ok", "a.py", "y = 2", "y = 3", ("t",), "y")
    assert mutants.apply(ok, tmp_path) == "x = 1\nx = 1\ny = 2\n" and "y = 3" in (tmp_path / "a.py").read_text()
    for old, count in (("x = 1", "2 times"), ("z = 0", "0 times")):
        with pytest.raises(ValueError, match=count):
            mutants.apply(mutants.Mutant("bad", "a.py", old, "q", ("t",), "?"), tmp_path)
    with pytest.raises(ValueError, match="does not exist"):
        mutants.apply(mutants.Mutant("gone", "b.py", "x", "y", ("t",), "?"), tmp_path)


def test_list_and_only(mutants, capsys):
    assert mutants.main(["--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(mutants.MUTANTS) and lines[0].split()[0] == mutants.MUTANTS[0].name
    assert mutants.main(["--list", "--only", "tau-k-20"]) == 0
    assert capsys.readouterr().out.split()[0] == "tau-k-20"
    with pytest.raises(SystemExit, match="no mutant 'nope'"):
        mutants.main(["--only", "nope"])
