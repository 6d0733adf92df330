"""The world-2 agent (issue 13): its card says how it was made and where its budget was chosen, it
is bound to the world-2 aesthetic model, and on fresh starts in world 2 (a seed no evaluation of
it used) it still beats Random by a wide margin and matches its card's Table II."""

from __future__ import annotations

import json

import pytest

import autophoto  # noqa: F401
from autophoto.agents.baselines import make_baseline
from autophoto.agents.ppo import load_agent
from autophoto.evaluation import protocol as P
from autophoto.evaluation.methods import make_method
from autophoto.paths import SHIPPED_AESTHETIC_W2, SHIPPED_AGENT_W2, SHIPPED_IMITATION_W2

CARD = json.loads(SHIPPED_AGENT_W2.with_suffix(".json").read_text())
# two apartments and one loft of the test splits, 16 fresh starts each (seed 777, not the
# protocol's 0), in world 2; banks of the paper's 2000 views, built once
FRESH_SCENES = [("apartments", 1005), ("apartments", 1012), ("lofts", 2009)]
FRESH_SEED = 777
EPISODES = 16


def test_card_describes_the_chain_it_was_trained_on():
    assert CARD["command"].startswith("autophoto train --preset cpu") and "--set world=2" in CARD["command"]
    assert dict(CARD["config"]["env_settings"]) == {"world": 2}
    assert CARD["aesthetic_model"] == "autophoto/weights/aesthetic-cpu-w2.pt"
    # a fine-tune of the 400k-step world-2 run: the steps count both parts, one learning curve
    init = CARD["init_from"]
    assert CARD["config"]["init_from"] and init["num_timesteps"] >= 400_000
    assert CARD["steps"] > init["num_timesteps"] and len(init["sha256"]) == 64
    steps = [r["steps"] for r in CARD["learning_curve"]]
    assert steps == sorted(steps) and steps[0] < init["num_timesteps"] < steps[-1]
    assert CARD["choices_made_on"] == "apartments/val"
    t2 = CARD["metrics"]["table2"]
    assert t2["episodes_per_scene"] == 100 and t2["env_kwargs"] == {"world": 2}


def test_it_is_bound_to_the_world_2_aesthetic_model():
    from autophoto.aesthetics.model import Scorer, load_weights

    h = Scorer(load_weights(SHIPPED_AESTHETIC_W2)).hash
    assert load_agent(SHIPPED_AGENT_W2).scorer_hash == CARD["aesthetic_hash"] == h
    assert CARD["metrics"]["table2"]["scorer_hash"] == h


@pytest.mark.slow
def test_on_fresh_world_2_starts_it_beats_random_and_matches_its_card():
    from autophoto.aesthetics.model import Scorer, load_weights

    scorer = Scorer(load_weights(SHIPPED_AESTHETIC_W2))
    methods = {"autophoto": load_agent(SHIPPED_AGENT_W2), "random": make_baseline("random"),
               "imitation": make_method("imitation", world=2)}
    res = P.evaluate(methods, FRESH_SCENES, episodes_per_scene=EPISODES, seed=FRESH_SEED, scorer=scorer,
                     env_kwargs={"world": 2}, progress=False)
    ours, rnd = res["methods"]["autophoto"]["all"], res["methods"]["random"]["all"]
    assert ours["n"] == len(FRESH_SCENES) * EPISODES
    # a gap of 30 points is > 3.5 standard errors of the difference at N = 48 for these rates
    assert ours["success_rate"] - rnd["success_rate"] >= 0.30, (ours, rnd)
    assert ours["forced_capture_rate"] <= 0.05  # the failure issue 13 was filed for
    ref = CARD["metrics"]["table2"]["autophoto"]["all"]["success_rate"]
    assert abs(ours["success_rate"] - ref) <= 4 * max(ours["success_se"], 0.05)
    # the world-2 imitation policy (card: 35.0 / 28.1 % against Random's 15.1 / 15.0 %) in line with its card
    il = res["methods"]["imitation"]["all"]
    il_card = json.loads(SHIPPED_IMITATION_W2.with_suffix(".json").read_text())
    assert il_card["config"]["env_settings"] == {"world": 2}
    il_ref = il_card["metrics"]["table2"]["imitation"]["all"]["success_rate"]
    assert abs(il["success_rate"] - il_ref) <= 4 * max(il["success_se"], 0.05), (il, il_ref)
    assert ours["success_rate"] - il["success_rate"] >= 0.2, (ours, il)


def test_its_preference_study_is_recorded_from_its_own_table2():
    study = CARD["metrics"]["preference_study"]
    assert "--set world=2" in study["command"] and "table2_autophoto600k" in study["command"]
    assert study["n_kept"] >= 16 and study["mean"] > 0.5 and study["t"] > 3
