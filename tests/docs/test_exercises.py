"""Every exercise's answer code runs.

Convention (notebooks/src/NN_*.py): an exercise's answer is a markdown block
``<details><summary>Answer</summary> ... </details>``; the code a reader runs for it is the
fenced ```` ```python ```` blocks inside that block. An answer block is written to run as a new
cell at the end of its notebook: it may use every name the notebook's cells defined, and it
re-does whatever cell it changes (with the change) rather than asking to edit that cell.

Each test runs one notebook's code cells in quick mode (``AUTOPHOTO_QUICK=1``) in one namespace,
in the notebook folder (as nbmake does, so the view banks in ``notebooks/runs`` are shared), then
each answer's code in that namespace, and checks it raises nothing. Where an answer states a value
(a sum, an angle, a count), ``CHECKS`` below compares the names the answer's code set with it.
"""

from __future__ import annotations

import math
import os
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted((ROOT / "notebooks" / "src").glob("*.py"))

ANSWER = re.compile(r"<details><summary>Answer</summary>(.*?)</details>", re.S)
FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def cells(src: Path):
    """``[(kind, text)]`` of a notebook source, as jupytext reads it (`make notebooks`)."""
    import jupytext

    return [(c.cell_type, c.source) for c in jupytext.read(src).cells]


def answers(src: Path) -> list[list[str]]:
    """Per answer block of ``src``, in order, the code of its ```python blocks."""
    out = []
    for kind, text in cells(src):
        if kind == "markdown":
            out += [FENCE.findall(block) for block in ANSWER.findall(text)]
    return out


def _close(a, b, tol):
    return math.isclose(float(a), float(b), abs_tol=tol)


# notebook stem -> {answer index (0-based): check of the namespace after that answer ran}
CHECKS = {
    "01_aesthetics": {
        1: lambda ns: _close(ns["hinge"][1.0] / ns["hinge"][0.5], 2.0, 1e-9) and _close(ns["sim"][1] / ns["sim"][2], 4.0, 1e-9),
    },
    "02_mujoco_scenes": {
        0: lambda ns: ns["turned"] == ns["start"] and (ns["hit"] or ns["back"] == ns["start"]),
        1: lambda ns: _close(ns["fovy"], 58.7, 0.05),
        2: lambda ns: ns["slowdown"] < (224 / 128) ** 2,
    },
    "03_reward_shaping": {
        0: lambda ns: (_close(ns["sums"]["score_diff"], 0.0, 1e-6) and _close(ns["sums"]["time_penalty"], -0.33, 1e-9)
                       and _close(ns["sums"]["exploration"], 1.2, 0.01)
                       and _close(ns["late"]["exploration"], 12 * 0.1 * 0.9999**50_000, 1e-4)),
        1: lambda ns: _close(ns["sums"]["time_penalty"], -2.03, 1e-9),
        2: lambda ns: ns["rates"][2] < 0.01,
    },
    "04_ppo_lstm_training": {
        0: lambda ns: ns["n_multi"] - ns["n_last"] == (480 - 256) * 512,
        3: lambda ns: (set(ns["runs"]) == {"as in section 2", "ent_coef 0.1", "clip_range 0.05"}
                       and all(d["iterations"] > 0 and {"entropy", "approx_kl", "clip_fraction"} <= set(d)
                               for d in ns["runs"].values())),
    },
    "05_baselines_evaluation": {
        0: lambda ns: _close(ns["se"][6], 0.20, 0.005) and _close(ns["se"][24], 0.10, 0.005),
    },
}


def run_notebook_then_answers(src: Path):
    """Run ``src``'s cells, then its answers (in this process: :func:`test_answers_run` calls it in
    a fresh one, since a notebook and its answers may change module state, e.g. register a variant)."""
    os.environ["AUTOPHOTO_QUICK"] = "1"
    os.environ["MPLBACKEND"] = "Agg"
    os.chdir(ROOT / "notebooks")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns = {"__name__": "__main__"}
    for kind, text in cells(src):
        if kind == "code":
            exec(compile(text, f"{src.name} (cell)", "exec"), ns)  # noqa: S102 - the notebook's own code
            plt.close("all")
    blocks = answers(src)
    checks = CHECKS.get(src.stem, {})
    assert set(checks) <= set(range(len(blocks))), f"{src.name}: a check names an answer that is not there"
    for i, codes in enumerate(blocks):
        for code in codes:
            exec(compile(code, f"{src.name} (answer {i + 1})", "exec"), ns)  # noqa: S102
            plt.close("all")
        if i in checks:
            assert checks[i](ns), f"{src.name}: answer {i + 1} does not show what its text says"
    return blocks


def test_every_answer_follows_the_convention():
    """Every exercise has one answer block, and an answer that asks to run code carries it."""
    for src in SOURCES:
        text = src.read_text()
        n_questions = len(re.findall(r"\*\*Question \d+\.\*\*", text))
        blocks = answers(src)
        assert len(blocks) == n_questions, f"{src.name}: {n_questions} questions, {len(blocks)} answers"
        assert any(blocks), f"{src.name}: no answer carries code"


@pytest.mark.slow
@pytest.mark.parametrize("src", SOURCES, ids=[s.stem for s in SOURCES])
def test_answers_run(src):
    """Each notebook and its answers in a fresh interpreter, so that nothing they change leaks
    into the rest of the suite."""
    import subprocess

    r = subprocess.run([sys.executable, __file__, src.stem], capture_output=True, text=True, timeout=1800,
                       env={**os.environ, "AUTOPHOTO_QUICK": "1", "MPLBACKEND": "Agg"})
    assert r.returncode == 0, f"{src.name}:\n{r.stdout[-2000:]}\n{r.stderr[-4000:]}"
    assert f"answers ran: {src.stem}" in r.stdout


if __name__ == "__main__":  # one notebook and its answers: python tests/docs/test_exercises.py NN_name
    stem = sys.argv[1]
    blocks = run_notebook_then_answers(next(s for s in SOURCES if s.stem == stem))
    assert blocks, f"{stem}: no answers"
    print(f"answers ran: {stem} ({len(blocks)} answers)")
