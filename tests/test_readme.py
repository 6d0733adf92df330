"""The README's python blocks run as written (each in a fresh interpreter, in an empty folder, so
what they write lands there), and the commands it lists exist."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"^```python\n(.*?)^```", (ROOT / "README.md").read_text(), flags=re.S | re.M)


def test_the_readme_has_python_blocks():
    assert len(BLOCKS) >= 2


@pytest.mark.slow
@pytest.mark.parametrize("i", range(len(BLOCKS)))
def test_readme_python_block_runs(i, tmp_path):
    env = {**os.environ, "AUTOPHOTO_QUICK": "1", "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", BLOCKS[i]], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, f"README python block {i + 1} fails:\n{BLOCKS[i]}\n{out.stderr[-3000:]}"


def test_every_autophoto_command_in_the_readme_exists():
    from autophoto.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")  # noqa: SLF001 - argparse's own list
    names = set(sub.choices)
    used = set(re.findall(r"`autophoto ([a-z][a-z-]*)", (ROOT / "README.md").read_text()))
    assert used and used <= names, f"README names commands that do not exist: {sorted(used - names)}"
