"""The results pages (docs/results/*.md) state the shipped files' numbers, not hand-copied ones:
Table II's page holds the shipped table, where its captures are and its per-mood breakdown
exactly as the code renders them from autophoto/weights/table2.gz, with the commands of its
card; the preference study is the agent's card; the blur
pooling table is docs/shift_stability.json's. (Table III and the loss ablation: their own tests.)"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from autophoto.cards import read_card
from autophoto.evaluation import protocol as P

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results"
T2 = P.load_shipped_table2()


def page(name: str) -> str:
    return (RESULTS / name).read_text(encoding="utf-8")


def test_table2_page_holds_the_shipped_table_its_places_and_its_commands():
    text = page("table2.md")
    assert P.table2_markdown(T2) in text
    assert P.table2_places_markdown(T2) in text
    for command in read_card(P.shipped_table2_path()).command.split(" && "):
        assert command in text, command
    assert "](../table2.png)" in text and (ROOT / "docs" / "table2.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_table2_page_holds_the_per_mood_breakdown_of_the_shipped_table():
    from autophoto.evaluation import breakdown as B

    rows = B.breakdown(T2, by=("family", "mood"), methods=["autophoto"])
    assert B.breakdown_markdown(rows) in page("table2.md")


def test_study_page_states_the_agents_study_from_its_card():
    s = read_card(ROOT / "autophoto" / "weights" / "agent-cpu.json").metrics["preference_study"]
    row = f"**{s['mean']:.3f} ± {s['se']:.3f}** | {s['n_judgements']} | {s['n_kept']} | {s['t']:.1f} |"
    text = page("study.md")
    assert row in text, row
    assert s["command"] in text  # the page's command is the card's (plus --record-card)


def test_blur_pooling_table_is_the_measured_json():
    data = json.loads((ROOT / "docs" / "shift_stability.json").read_text())
    text = page("table1.md")
    assert data["command"] in text
    for name, curve in data["curves"].items():
        cells = " | ".join(f"{curve[px]:.3f}" for px in (1, 4, 8))
        assert f"| {name} | {cells} |" in text, name


@pytest.mark.slow
def test_table2_page_holds_how_the_episodes_went():
    from autophoto.evaluation import breakdown as B

    rows = B.behaviour(T2, by="family", methods=["autophoto", "keyframe", "imitation", "greedy", "random"])
    assert B.behaviour_markdown(rows, by="family") in page("table2.md")
    assert "autophoto breakdown --results runs/eval-fix/table2.json --by family --behaviour" in page("table2.md")
