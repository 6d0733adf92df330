"""Each world has a shipped chain (aesthetic model, VEN-like model, agent, imitation policy), and
every default picks the one of the world it runs in: a user who passes ``--set world=2`` gets the
world-2 agent scored by the world-2 model, never a mix that the scorer check then refuses."""

from __future__ import annotations

import argparse

import pytest

import autophoto  # noqa: F401
from autophoto._io import read_card
from autophoto.aesthetics.model import Scorer, load_weights
from autophoto.agents.ppo import load_agent
from autophoto.env.photo_env import default_scorer, scorer_for
from autophoto.evaluation import protocol as P
from autophoto.evaluation.methods import make_method
from autophoto.paths import SHIPPED_CHAINS, WEIGHTS_DIR, shipped
from autophoto.world.scenes import WORLDS


def test_every_world_has_a_complete_chain_of_existing_artifacts():
    assert tuple(SHIPPED_CHAINS) == WORLDS
    for world, chain in SHIPPED_CHAINS.items():
        assert set(chain) == {"aesthetic", "ven", "agent", "imitation"}
        for kind, path in chain.items():
            assert path.parent == WEIGHTS_DIR and path.is_file() and path.with_suffix(".json").is_file(), (world, kind)
            assert shipped(kind, world) == path
    assert len({p for c in SHIPPED_CHAINS.values() for p in c.values()}) == 4 * len(WORLDS)  # no file shared
    with pytest.raises(ValueError, match="no shipped chain for world 3"):
        shipped("agent", 3)
    with pytest.raises(ValueError, match="unknown shipped artifact 'policy'.*aesthetic"):
        shipped("policy", 2)


@pytest.mark.slow
@pytest.mark.parametrize("world", WORLDS)
def test_each_chain_is_bound_together(world):
    """The agent and the imitation policy of a world were trained on that world's aesthetic model,
    in that world; the VEN-like model and ours were measured on that world's held-out sets."""
    scorer = default_scorer(world)
    assert scorer.hash == Scorer(load_weights(shipped("aesthetic", world))).hash
    agent = make_method("autophoto", world=world)
    imitation = make_method("imitation", world=world)
    assert agent.scorer_hash == imitation.scorer_hash == scorer.hash
    assert load_agent(world=world).scorer_hash == scorer.hash
    assert scorer_for(agent).hash == scorer.hash  # the runtime's default for a given agent
    for kind in ("agent", "imitation"):
        env = dict(read_card(shipped(kind, world))["config"].get("env_settings") or {})
        assert env.get("world", 1) == world, kind
    for kind in ("aesthetic", "ven"):
        assert read_card(shipped(kind, world)).get("world", 1) == world, kind


@pytest.mark.slow
def test_the_chains_differ_and_a_mix_is_refused():
    from autophoto.agents.common import check_scorer

    assert default_scorer(1).hash != default_scorer(2).hash
    with pytest.raises(ValueError, match=r"world 2's shipped model, aesthetic-cpu-w2.pt: --set world=2"):
        check_scorer(load_agent(world=2), default_scorer(1))


def test_a_cards_own_world_is_its_standard_protocol(tmp_path):
    """Table II of the world-2 agent in world 2 is the standard protocol of its card (recorded
    without --record-nonstandard); the same evaluation in world 1 is not, and says so."""
    import shutil

    scenes = [list(k) for k in P.scene_keys(list(P.STANDARD_SPLITS))]
    card = tmp_path / "agent.json"
    shutil.copyfile(shipped("agent", 2).with_suffix(".json"), card)
    want = P.standard_protocol(read_card(shipped("agent", 2)))
    assert want["env_kwargs"] == {"world": 2} and P.standard_protocol(read_card(shipped("agent", 1)))["env_kwargs"] == {}
    config = {"scenes": scenes, "episodes_per_scene": want["episodes_per_scene"], "seed": want["seed"]}
    P.check_card_record(card, {**config, "env_kwargs": {"world": 2}})  # standard: no error
    with pytest.raises(ValueError, match=r'environment settings \{\} instead of \{"world": 2\}'):
        P.check_card_record(card, config)
    with pytest.raises(ValueError, match="record-nonstandard"):
        P.check_card_record(card, {**config, "env_kwargs": {"world": 2, "tau_k": 50}})


def test_cli_weights_follow_the_commands_world():
    from autophoto import cli

    def ns(**kw):
        return argparse.Namespace(**{"weights": None, "settings": [], **kw})

    assert cli._weights_of(ns()) == str(shipped("aesthetic", 1))
    assert cli._weights_of(ns(world=2)) == str(shipped("aesthetic", 2))
    assert cli._weights_of(ns(settings=[("world", 2)])) == str(shipped("aesthetic", 2))
    assert cli._weights_of(ns(weights="mine.pt", world=2)) == "mine.pt"
    card = cli._artifact_card("imitation", argparse.Namespace(agent=None, imitation=None, settings=[("world", 2)]))
    assert card == shipped("imitation", 2).with_suffix(".json")
