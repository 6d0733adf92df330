"""The README is the entry point and the docs pages hold the rest: the README stays short (under
300 lines), names no issue and tells no history, its one results table is the shipped Table II
(every number of it also in the docs page it cites, with the command that made it), and it links
every docs page; the python blocks of the README and of the docs pages run as written (each in a
fresh interpreter, in an empty folder, so what they write lands there), and every command they
name exists."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")
PAGES = sorted(p for p in (ROOT / "docs").rglob("*.md") if "_build" not in p.parts)
TEXTS = {p: p.read_text(encoding="utf-8") for p in [ROOT / "README.md", *PAGES]}
BLOCKS = [b for text in TEXTS.values() for b in re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)]
MAX_LINES = 300


def section(text: str, heading: str) -> str:
    start = text.index(heading)
    end = text.find("\n## ", start + len(heading))
    return text[start:] if end < 0 else text[start:end]


def test_the_readme_and_the_pages_have_python_blocks():
    assert len(BLOCKS) >= 2


@pytest.mark.slow
@pytest.mark.parametrize("i", range(len(BLOCKS)))
def test_python_block_runs(i, tmp_path):
    env = {**os.environ, "AUTOPHOTO_QUICK": "1", "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", BLOCKS[i]], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, f"python block {i + 1} fails:\n{BLOCKS[i]}\n{out.stderr[-3000:]}"


def test_every_autophoto_command_in_the_readme_and_the_pages_exists():
    from autophoto.cli import ALIASES, COMMANDS

    names = {w[0] for w in COMMANDS} | set(ALIASES)
    for path, text in TEXTS.items():
        code = "\n".join(re.findall(r"^```[a-z]*\n(.*?)^```", text, flags=re.S | re.M))
        used = set(re.findall(r"`autophoto ([a-z][a-z-]*)", text)) | set(re.findall(r"^autophoto ([a-z][a-z-]*)", code,
                                                                                     flags=re.M))
        assert used <= names, f"{path.relative_to(ROOT)} names commands that do not exist: {sorted(used - names)}"


def test_the_readme_is_an_entry_point():
    assert len(README.splitlines()) < MAX_LINES
    for heading in ("## Start here", "## Notebooks", "## Results", "## Read more", "## Layout"):
        assert f"\n{heading}" in README, heading
    assert "make demo" in README and "make test" in README and "make lab" in README and "make reproduce" in README
    assert "](docs/capture_initial.jpg)" in README and "](docs/capture_captured.jpg)" in README
    assert README.count("\n|:---|") + README.count("\n|---|") <= 3  # the notebooks, the picture, Table II


def test_no_issue_numbers_and_no_history_where_a_user_reads():
    for path, text in TEXTS.items():
        name = path.relative_to(ROOT)
        assert not re.search(r"issue\s*#?\d", text, flags=re.I), f"{name} names an issue"
        assert not re.search(r"\(was:|not run yet|this session|before this section", text, flags=re.I), name
    assert not re.search(r"\bsession\b|\bwas:|\bearlier\b", README, flags=re.I)


def test_the_readme_links_every_docs_page_and_its_links_hold():
    for page in PAGES:
        assert f"]({page.relative_to(ROOT).as_posix()}" in README, f"README does not link {page.relative_to(ROOT)}"
    for href in re.findall(r"\]\(([^)\s]+)\)", README):
        if "://" in href or href.startswith("#"):
            continue
        assert (ROOT / href.partition("#")[0]).exists(), href


def test_the_results_table_is_the_shipped_table_and_its_page_holds_every_number():
    from autophoto.cards import read_card
    from autophoto.evaluation import protocol as P

    results = section(README, "## Results")
    shipped = P.load_shipped_table2()
    rows = P.table2_markdown(shipped).split("\n\n")[0].strip()
    assert rows in results  # the file's numbers, not hand-copied ones
    table = [line for line in results.splitlines() if line.startswith("|")]
    assert table == rows.splitlines()
    cited = re.findall(r"\]\((docs/results/[a-z0-9-]+\.md)\)", results)
    assert cited == ["docs/results/table2.md"], cited
    page = (ROOT / cited[0]).read_text(encoding="utf-8")
    numbers = re.findall(r"\d+(?:\.\d+)?", "\n".join(table[2:]))
    assert numbers and [n for n in numbers if n not in page] == []
    # the command beside the table is the one the card records for the AutoPhoto row, and the page
    # gives them all (three evaluations, then the same three for the homes run again)
    commands = read_card(P.shipped_table2_path()).command.split(" && ")
    ours = [c for c in commands if "--methods autophoto" in c]
    assert len(commands) == 6 and len(ours) == 2 and ours[0] in results
    assert all(c in page for c in commands)
