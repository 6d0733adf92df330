"""Command lines recorded by earlier versions (the shipped cards', the pages') run today: renamed
options are shown in today's spelling, and every such line parses with today's command line."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

from autophoto import cli
from autophoto.cli.spelling import current_spelling

ROOT = Path(__file__).resolve().parents[2]


def _recorded(obj):
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k == "command" and isinstance(v, str):
                yield v
            else:
                yield from _recorded(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _recorded(v)


def _lines(command: str):
    for part in re.split(r"\s*(?:;|&&)\s*", command):
        argv = shlex.split(part)
        if argv and argv[0] == "autophoto":
            yield argv[1:]


def test_every_command_a_shipped_card_records_parses_today():
    seen = 0
    for card in sorted((ROOT / "autophoto" / "weights").glob("*.json")):
        for command in _recorded(json.loads(card.read_text(encoding="utf-8"))):
            for argv in _lines(current_spelling(command)):
                cli.parse_command(argv)  # a renamed option not translated fails here
                seen += 1
    assert seen >= 15


@pytest.mark.parametrize("old, new", [
    ("autophoto train --preset cpu --out r --steps 200000", "autophoto train --preset cpu --out r --total-steps 200000"),
    ("autophoto ablate --preset cpu --out g --no-spread", "autophoto ablate --agent.preset cpu --out g --spread-seed None"),
    ("autophoto train --out r --set reward.time_penalty=0 --set tau_k=50 --set reward.exploration=1",
     "autophoto train --out r --env.reward.no-time-penalty --env.tau-k 50"),
    ("autophoto ablate --out g --set tau_k=2000", "autophoto ablate --out g --agent.env.tau-k 2000"),
    ("autophoto train --out r --ray; autophoto evaluate --json x.json", "autophoto train --out r --ray local; "
                                                                        "autophoto evaluate --json x.json"),
    ("autophoto evaluate --split apartments/test && autophoto study", "autophoto evaluate --split apartments/test && "
                                                                      "autophoto study"),
])
def test_renamed_options_in_todays_spelling(old, new):
    assert current_spelling(old) == new
    for argv in _lines(new):
        cli.parse_command(argv)
    assert current_spelling(new) == new  # today's spelling is kept


def test_the_commands_on_the_pages_parse_today():
    """Every complete ``autophoto ...`` line in a fenced block of the README and the docs pages
    (no placeholder, alternative or optional part) parses with today's command line."""
    texts = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "docs" / "results").glob("*.md"))]
    seen = 0
    for path in texts:
        text = path.read_text(encoding="utf-8")
        for block in re.findall(r"^```[a-z]*\n(.*?)^```", text, flags=re.S | re.M):
            for line in block.replace("\\\n", " ").splitlines():
                line = line.split("  #")[0].strip()
                if not line.startswith("autophoto ") or re.search(r"[\[\]|<>]|\.\.\.|\b[A-Z]{2,}\b", line):
                    continue
                for argv in _lines(line):
                    try:
                        cli.parse_command(argv)
                    except Exception as e:  # noqa: BLE001 - the page and the line are the message
                        pytest.fail(f"{path.relative_to(ROOT)}: {line}\n{e}")
                    seen += 1
    assert seen >= 20
