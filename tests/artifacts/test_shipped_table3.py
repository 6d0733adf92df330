"""The shipped Table III (weights/table3.gz) and the three agents shipped beside it
(weights/ablate-{full,no-lstm,five-actions}.pt): the card is verified before the table is read;
the grid is the one the code defines (variants, budget, seeds, the shipped chain, protocol); every row
is complete and its numbers are those of its own episodes; the card's, the results page's
(docs/results/table3.md) and the figure's numbers are the file's; and each shipped agent, re-measured on fresh starts (a seed no
evaluation of it used), is in line with its row."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from autophoto._io import ArtifactError
from autophoto.cards import read_card, verify_artifact
from autophoto.evaluation import ablate as A
from autophoto.evaluation.protocol import scene_keys
from autophoto.paths import SHIPPED_AESTHETIC

ROOT = Path(__file__).resolve().parents[2]
T3 = A.load_shipped_table3()
CFG = A.AblationConfig.from_json(T3["config"]) if T3 else None
# fresh starts: seed 777 (the table's evaluation used seed 0), one apartment and one loft of the test
# splits (those test_shipped_agent uses too, so their view banks are built once)
FRESH_SCENES = [("apartments", 1005), ("lofts", 2009)]
FRESH_SEED = 777
EPISODES = 16


def test_it_is_the_grid_the_code_defines():
    assert T3 is not None and T3["kind"] == A.TABLE3_KIND
    want = A.AblationConfig(weights="autophoto/weights/aesthetic-cpu.pt")
    assert CFG == want and CFG.agent.total_steps == A.ABLATION_STEPS
    assert set(T3["variants"]) == set(A.VARIANTS)
    n_scenes = {fam: sum(1 for f, _ in scene_keys(list(CFG.splits)) if f == fam) for fam in ("apartments", "lofts")}
    for name, row in T3["variants"].items():
        v = A.VARIANTS[name]
        assert row["label"] == v.label and row["removes"] == v.removes, name
        want_seeds = {"0", "1"} if name in A.SPREAD_VARIANTS else {"0"}
        assert set(row["seeds"]) == want_seeds, name
        for seed, s in row["seeds"].items():
            assert s["learning_curve"][-1]["steps"] >= CFG.agent.total_steps - 8192, (name, seed)  # trained to the budget
            for fam, f in s["families"].items():
                n = n_scenes[fam] * CFG.episodes_per_scene
                assert f["n"] == n == len(f["episode_steps"]), (name, seed, fam)
                p = f["success_rate"]
                assert f["success_se"] == pytest.approx(math.sqrt(p * (1 - p) / n))
                # the summary is its own episodes': median length, and every move counted
                assert f["median_steps"] == float(np.median(f["episode_steps"])), (name, seed, fam)
                assert sum(f["moves"].values()) == sum(k - 1 for k in f["episode_steps"]), (name, seed, fam)
        assert row["families"] == row["seeds"]["0"]["families"]
        if name in A.SPREAD_VARIANTS:
            for fam, sd in row["seed_spread"].items():
                rates = [row["seeds"][s]["families"][fam]["success_rate"] for s in ("0", "1")]
                assert sd == pytest.approx(abs(rates[0] - rates[1]) / math.sqrt(2)), (name, fam)


def test_the_card_is_checked_first_and_holds_the_files_numbers(tmp_path):
    card = read_card(A.SHIPPED_TABLE3)
    assert card.command.startswith("autophoto ablate --preset cpu") and "world" not in card.command
    assert card.data["missing"] == [] and card.seed == {"train": 0, "spread": 1, "eval": 0}
    assert card.metrics["markdown"] == A.table3_markdown(T3)
    for name, row in T3["variants"].items():
        for fam, f in row["families"].items():
            assert card.metrics["table3"][name][fam]["success_rate"] == f["success_rate"], (name, fam)
    from conftest import corrupted_copy

    copy = corrupted_copy(A.SHIPPED_TABLE3, tmp_path)
    with pytest.raises(ArtifactError, match="does not match its card"):
        verify_artifact(copy, required=True)


def test_the_results_page_gives_the_table_the_command_and_the_figure():
    section = (ROOT / "docs" / "results" / "table3.md").read_text(encoding="utf-8")
    from autophoto.cli.spelling import current_spelling

    assert current_spelling(read_card(A.SHIPPED_TABLE3).command) in section  # as it runs today
    assert A.table3_markdown(T3) in section and A.table3_drops_markdown(T3) in section
    assert A.table3_seeds_markdown(T3) in section
    for png in ("table3.png", "table3_moves.png", "table3_headings.png"):
        assert f"](../{png})" in section and (ROOT / "docs" / png).read_bytes()[:4] == b"\x89PNG", png


@pytest.mark.slow
def test_the_shipped_agents_are_the_tables_points():
    from autophoto.aesthetics.model import Scorer, load_weights
    from autophoto.agents.ppo import AgentConfig, load_agent

    h = Scorer(load_weights(SHIPPED_AESTHETIC)).hash
    for v in A.SHIPPED_AGENT_VARIANTS:
        path = A.shipped_agent_path(v)
        card = read_card(path)
        # the card's config (the flat form it was shipped with) migrated: the grid's point
        assert AgentConfig.from_json(card.config) == A.agent_config(CFG, v, 0), v
        assert card.steps >= CFG.agent.total_steps and card.aesthetic_hash == h == load_agent(path).scorer_hash, v
        assert card.metrics["table3"]["families"] == T3["variants"][v]["seeds"]["0"]["families"], v
        assert card.command == f"{read_card(A.SHIPPED_TABLE3).command} --only {v}", v
        assert A.point_agent(CFG, v, 0, ROOT / "runs" / "no-such-grid", train=False).scorer_hash == h


@pytest.mark.slow
@pytest.mark.parametrize("variant", A.SHIPPED_AGENT_VARIANTS)
def test_each_shipped_agent_on_fresh_starts_is_in_line_with_its_row(variant, tmp_path):
    from autophoto.evaluation import protocol as P

    agent = A.point_agent(CFG, variant, 0, tmp_path / "grid", train=False)
    config = P.EvalConfig(env=A.eval_config(CFG).env.replace(scenes=tuple(FRESH_SCENES)), episodes_per_scene=EPISODES,
                          seed=FRESH_SEED)
    res = P.evaluate({"autophoto": agent}, config, scorer=CFG.scorer(), progress=False)
    assert not (tmp_path / "grid").exists()  # nothing was trained
    for fam in ("apartments", "lofts"):
        ours = P.summarize([r for r in res["episodes"]["autophoto"] if r["family"] == fam])
        ref = T3["variants"][variant]["families"][fam]
        assert ours["n"] == EPISODES
        # 4 standard errors at N = 16 (floored at 0.1: a rate near 0 or 1 has a tiny binomial SE)
        assert abs(ours["success_rate"] - ref["success_rate"]) <= 4 * max(ours["success_se"], 0.1), (fam, ours, ref)
        assert ours["forced_capture_rate"] <= ref["forced_capture_rate"] + 0.3, (fam, ours, ref)
