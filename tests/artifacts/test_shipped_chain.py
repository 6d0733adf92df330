"""The package ships one chain (aesthetic model, VEN-like model, agent, imitation policy), every
default reads it, and what earlier versions stored of the homes' retired first looks is read
as nothing when it names the looks kept, and refused, naming the commit that reads it,
otherwise."""

from __future__ import annotations

import json

import pytest

import autophoto  # noqa: F401
from autophoto.aesthetics.model import Scorer, load_weights
from autophoto.agents.ppo import AgentConfig, load_agent
from autophoto.cards import read_card
from autophoto.env import settings
from autophoto.env.config import RETIRED, EnvConfig
from autophoto.env.photo_env import default_scorer, scorer_for
from autophoto.evaluation import protocol as P
from autophoto.evaluation.methods import make_method
from autophoto.paths import RETIRED_AT, SHIPPED_CHAIN, WEIGHTS_DIR, shipped


def test_the_chain_is_complete_and_carded():
    assert set(SHIPPED_CHAIN) == {"aesthetic", "ven", "agent", "imitation"}
    for kind, path in SHIPPED_CHAIN.items():
        assert path.parent == WEIGHTS_DIR and path.is_file() and path.with_suffix(".json").is_file(), kind
        assert shipped(kind) == path
        card = read_card(path)
        assert card.made_in_world == 2 and RETIRED_AT in card.history, kind
    assert len(set(SHIPPED_CHAIN.values())) == 4
    with pytest.raises(ValueError, match="unknown shipped artifact 'policy'.*aesthetic"):
        shipped("policy")
    # nothing in the package is named after a world any more
    assert not [p.name for p in WEIGHTS_DIR.iterdir() if "-w1" in p.name or "-w2" in p.name]


@pytest.mark.slow
def test_the_chain_is_bound_together():
    """The agent and the imitation policy were trained on the shipped aesthetic model."""
    scorer = default_scorer()
    assert scorer.hash == Scorer(load_weights(shipped("aesthetic"))).hash
    agent, imitation = make_method("autophoto"), make_method("imitation")
    assert agent.scorer_hash == imitation.scorer_hash == scorer.hash == load_agent().scorer_hash
    assert scorer_for(agent).hash == scorer.hash  # the runtime's default for a given agent
    from autophoto.agents.imitation import ImitationConfig

    for kind, cls in (("agent", AgentConfig), ("imitation", ImitationConfig)):  # the paper's env
        env = cls.from_json(read_card(shipped(kind)).config).env
        assert env == EnvConfig(scenes=tuple(("apartments", s) for s in range(32))), kind


def test_a_card_records_the_papers_environment_as_its_standard_protocol(tmp_path):
    import shutil

    scenes = [list(k) for k in P.scene_keys(list(P.STANDARD_SPLITS))]
    card = tmp_path / "agent.json"
    shutil.copyfile(shipped("agent").with_suffix(".json"), card)
    want = P.standard_protocol(read_card(shipped("agent")))
    assert want["env_kwargs"] == {}
    config = {"scenes": scenes, "episodes_per_scene": want["episodes_per_scene"], "seed": want["seed"]}
    P.check_card_record(card, config)  # standard: no error
    with pytest.raises(ValueError, match="record-nonstandard"):
        P.check_card_record(card, {**config, "env_kwargs": {"tau_k": 50}})


def test_cli_defaults_are_the_shipped_chain():
    from autophoto import cli
    from autophoto.cli._base import weights_of

    assert weights_of(None) == str(shipped("aesthetic")) and weights_of("mine.pt") == "mine.pt"
    cmd = cli.parse_command(["evaluate"])
    assert cmd.card_of("imitation") == shipped("imitation").with_suffix(".json")
    assert cmd.card_of("autophoto") == shipped("agent").with_suffix(".json")


# ------------------------------------------------------------------------------ the retired looks
def test_the_retired_setting_is_no_setting():
    (key, kept), = RETIRED.items()
    assert key not in EnvConfig.field_names() and key not in settings.keys()
    with pytest.raises(settings.SettingError, match=f"'{key}' is no longer a setting.*docs/worlds.md"):
        settings.apply(EnvConfig(), {key: kept})
    with pytest.raises(TypeError, match="unknown environment option"):
        EnvConfig().replace(**{key: kept})


def test_stored_settings_of_the_kept_looks_read_as_nothing_others_are_refused():
    (key, kept), = RETIRED.items()
    assert settings.stored({key: kept, "tau_k": 50}) == {"tau_k": 50}
    with pytest.raises(settings.SettingError, match=f"made with {key}=1.*git checkout {RETIRED_AT}"):
        settings.stored({key: 1}, "run/config.json")
    # an agent's configuration as an earlier version wrote it
    flat = {"preset": "cpu", "split": "apartments/train", "scenes": [], "bank_size": 2000}
    old = {**flat, "env_settings": {key: kept, "tau_k": 50}}
    assert AgentConfig.from_json(old).env == EnvConfig(tau_k=50)
    with pytest.raises(ValueError, match=RETIRED_AT):
        AgentConfig.from_json({**old, "env_settings": {key: 1}})
    # and the nested form, whose env held it
    nested = AgentConfig().to_json()
    assert AgentConfig.from_json({**nested, "env": {**nested["env"], key: kept}}) == AgentConfig()
    with pytest.raises(ValueError, match=RETIRED_AT):
        AgentConfig.from_json({**nested, "env": {**nested["env"], key: 1}})


def test_results_of_the_retired_looks_are_refused_the_kept_ones_read(tmp_path):
    from autophoto.evaluation.results import read_results

    res = P.load_shipped_table2()  # made by an earlier version in the kept looks: read, the key dropped
    assert res["config"].get("env_kwargs") == {}
    (key, kept), = RETIRED.items()
    raw = {"config": {"scenes": [["lofts", 2000]], "env_kwargs": {}},
           "episodes": {"random": [res["episodes"]["random"][0] | {"scene": "lofts/2000", "family": "lofts",
                                                                      "scene_seed": 2000}]},
           "versions": {"autophoto": "0.1.0"}}
    old = tmp_path / "old.json"
    old.write_text(json.dumps(raw))
    with pytest.raises(ValueError, match=f"autophoto 0.1 in the homes' first looks.*git checkout {RETIRED_AT}"):
        read_results(old)
    with pytest.raises(ValueError, match=RETIRED_AT):
        P.load_results(old)
    raw["config"]["env_kwargs"] = {key: kept}
    old.write_text(json.dumps(raw))
    assert read_results(old)["config"]["env_kwargs"] == {}
    raw["versions"]["autophoto"] = autophoto.__version__
    raw["config"]["env_kwargs"] = {}
    old.write_text(json.dumps(raw))
    assert read_results(old)["config"]["env_kwargs"] == {}
