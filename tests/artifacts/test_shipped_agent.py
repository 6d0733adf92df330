"""The shipped agent and imitation policy: their cards say how they were made and where the
agent's budget was chosen, both are bound to the shipped aesthetic model, and on fresh starts (a
seed no evaluation of them used) the agent beats Random and the imitation policy by a wide margin
and each matches its card's Table II."""

from __future__ import annotations

import json

import pytest

import autophoto  # noqa: F401
from autophoto.agents.baselines import make_baseline
from autophoto.agents.ppo import CPU, SHIPPED_AGENT, AgentConfig, load_agent
from autophoto.evaluation import protocol as P
from autophoto.evaluation.methods import SHIPPED_IMITATION, make_method

CARD = json.loads(SHIPPED_AGENT.with_suffix(".json").read_text())
# two apartments and one loft of the test splits, 16 fresh starts each (seed 777, not the
# protocol's 0); banks of the paper's 2000 views, built once
FRESH_SCENES = [("apartments", 1005), ("apartments", 1012), ("lofts", 2009)]
FRESH_SEED = 777
EPISODES = 16


def test_card_describes_how_the_agent_was_made():
    assert CARD["command"].startswith("autophoto train --preset cpu")
    assert "world" not in CARD["command"]
    assert AgentConfig.from_json(CARD["config"]).env == CPU.env  # the paper's env on the cpu preset's scenes
    assert CARD["config"]["preset"] == "cpu" and CARD["seed"] == CARD["config"]["seed"]
    assert CARD["aesthetic_model"] == "autophoto/weights/aesthetic-cpu.pt"
    assert {"torch", "stable_baselines3", "sb3_contrib", "mujoco"} <= set(CARD["versions"])
    assert SHIPPED_AGENT.stat().st_size < 8_000_000  # fp16, no optimiser moments
    # a fine-tune of a 400k-step run: the steps count both parts, one learning curve
    init = CARD["init_from"]
    assert CARD["config"]["init_from"] and init["num_timesteps"] >= 400_000
    assert CARD["steps"] > init["num_timesteps"] and len(init["sha256"]) == 64
    steps = [r["steps"] for r in CARD["learning_curve"]]
    assert steps == sorted(steps) and steps[0] < init["num_timesteps"] < steps[-1]
    assert "success_rate" in CARD["learning_curve"][-1]
    assert CARD["choices_made_on"] == "apartments/val"
    t2 = CARD["metrics"]["table2"]
    assert t2["episodes_per_scene"] == 100 and not t2.get("env_kwargs")
    assert CARD["made_in_world"] == 2


def test_shipped_agent_matches_the_shipped_aesthetic_model():
    # the agent sees the aesthetic model's features: shipping new aesthetic weights without
    # retraining the agent (or the other way round) must fail here
    from autophoto.env.photo_env import default_scorer

    assert load_agent().scorer_hash == CARD["aesthetic_hash"] == default_scorer().hash
    assert CARD["metrics"]["table2"]["scorer_hash"] == CARD["aesthetic_hash"]
    # and the imitation baseline's demonstrations were recorded on the same model's features
    assert make_method("imitation").scorer_hash == CARD["aesthetic_hash"]


@pytest.mark.slow
def test_on_fresh_starts_it_beats_random_and_imitation_and_matches_its_card():
    methods = {"autophoto": load_agent(), "random": make_baseline("random"), "imitation": make_method("imitation")}
    res = P.evaluate(methods, P.eval_config(FRESH_SCENES, episodes_per_scene=EPISODES, seed=FRESH_SEED), progress=False)
    ours, rnd = res["methods"]["autophoto"]["all"], res["methods"]["random"]["all"]
    assert ours["n"] == len(FRESH_SCENES) * EPISODES
    # a gap of 30 points is > 3.5 standard errors of the difference at N = 48 for these rates
    assert ours["success_rate"] - rnd["success_rate"] >= 0.30, (ours, rnd)
    assert ours["better_than_init_rate"] >= 0.6
    assert ours["forced_capture_rate"] <= 0.05  # it stops by itself, in every light
    ref = CARD["metrics"]["table2"]["autophoto"]["all"]["success_rate"]
    assert abs(ours["success_rate"] - ref) <= 4 * max(ours["success_se"], 0.05)
    # the imitation policy in line with its card, and well below the agent
    il = res["methods"]["imitation"]["all"]
    il_card = json.loads(SHIPPED_IMITATION.with_suffix(".json").read_text())
    assert il_card["command"].startswith("autophoto imitation train --preset cpu")
    assert il_card["data"]["n_demos"] >= 1000 and il_card["epochs"] == 50
    il_ref = il_card["metrics"]["table2"]["imitation"]["all"]["success_rate"]
    assert abs(il["success_rate"] - il_ref) <= 4 * max(il["success_se"], 0.05), (il, il_ref)
    assert ours["success_rate"] - il["success_rate"] >= 0.2, (ours, il)


def test_its_preference_study_is_recorded_from_its_own_table2():
    study = CARD["metrics"]["preference_study"]
    assert "world" not in study["command"] and study["command"].startswith("autophoto study --results ")
    assert study["n_kept"] >= 16 and study["mean"] > 0.5 and study["t"] > 3
