"""The shipped AutoPhoto agent loads, its card says how it was made, and it still beats Random
by a wide margin on start states it never saw (a seed the shipped evaluation did not use)."""

from __future__ import annotations

import json

import pytest

import autophoto  # noqa: F401
from autophoto.agents.baselines import make_baseline
from autophoto.agents.ppo import SHIPPED_AGENT, load_agent
from autophoto.evaluation import protocol as P

# two unseen apartments and one unseen loft; 16 fresh starts each (seed 777 is not the
# protocol's seed 0); banks are the paper's 2000 views (built once, ~17 s a scene)
FRESH_SCENES = [("apartments", 1017), ("apartments", 1018), ("lofts", 2016)]
FRESH_SEED = 777
EPISODES = 16


def test_card_describes_how_the_agent_was_made():
    card = json.loads(SHIPPED_AGENT.with_suffix(".json").read_text())
    assert card["command"].startswith("autophoto train --preset cpu")
    assert card["config"]["preset"] == "cpu" and card["seed"] == card["config"]["seed"]
    assert card["steps"] >= 100_000 and card["wall_minutes"] <= 90
    assert {"torch", "stable-baselines3", "sb3-contrib", "mujoco"} <= set(card["versions"])
    assert len(card["learning_curve"]) > 10 and "success_rate" in card["learning_curve"][-1]
    assert SHIPPED_AGENT.stat().st_size < 8_000_000  # fp16, no optimiser moments


def test_shipped_agent_matches_the_shipped_aesthetic_model():
    # the agent sees the aesthetic model's features: shipping new aesthetic weights without
    # retraining the agent (or the other way round) must fail here
    from autophoto.env.photo_env import default_scorer

    card = json.loads(SHIPPED_AGENT.with_suffix(".json").read_text())
    assert load_agent().scorer_hash == card["aesthetic_hash"] == default_scorer().hash
    assert card["metrics"]["table2"]["scorer_hash"] == card["aesthetic_hash"]
    # and the imitation baseline's demonstrations were recorded on the same model's features
    from autophoto.evaluation.methods import make_method

    assert make_method("imitation").scorer_hash == card["aesthetic_hash"]


@pytest.fixture(scope="module")
def fresh_results():
    from autophoto.evaluation.methods import make_method

    agent = load_agent()
    methods = {"autophoto": agent, "imitation": make_method("imitation"), "random": make_baseline("random")}
    return P.evaluate(methods, FRESH_SCENES, episodes_per_scene=EPISODES, seed=FRESH_SEED, progress=False)


@pytest.mark.slow
def test_shipped_agent_beats_random_by_a_wide_margin(fresh_results):
    ours = fresh_results["methods"]["autophoto"]["all"]
    rnd = fresh_results["methods"]["random"]["all"]
    n = ours["n"]
    assert n == len(FRESH_SCENES) * EPISODES
    # a gap of 30 points is > 3.5 standard errors of the difference at N = 48 for these rates
    # (shipped card, 20 episodes a scene: 95.8 / 80.3 % against Random's 15.2 / 16.4 %)
    assert ours["success_rate"] - rnd["success_rate"] >= 0.30, (ours, rnd)
    assert ours["better_than_init_rate"] >= 0.6
    card = json.loads(SHIPPED_AGENT.with_suffix(".json").read_text())
    ref = card["metrics"]["table2"]["autophoto"]["all"]["success_rate"]
    # and in line with its card's Table II (within 4 SE at N = 48)
    assert abs(ours["success_rate"] - ref) <= 4 * max(ours["success_se"], 0.05)


@pytest.mark.slow
def test_shipped_imitation_policy_still_beats_random(fresh_results):
    il = fresh_results["methods"]["imitation"]["all"]
    rnd = fresh_results["methods"]["random"]["all"]
    # its card (20 episodes a scene): 59.8 / 45.3 % against Random's 15.2 / 16.4 %
    assert il["success_rate"] - rnd["success_rate"] >= 0.20, (il, rnd)
    card = json.loads((SHIPPED_AGENT.parent / "imitation-cpu.json").read_text())
    assert card["command"].startswith("autophoto imitation train --preset cpu")
    assert card["data"]["n_demos"] >= 1000 and card["epochs"] == 50
    ref = card["metrics"]["table2"]["imitation"]["all"]["success_rate"]
    assert abs(il["success_rate"] - ref) <= 4 * max(il["success_se"], 0.05)
