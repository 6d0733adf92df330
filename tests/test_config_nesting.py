"""The configs nest instead of copying each other's fields: a config that holds another (an
``AgentConfig`` its ``env``, an ``EnvConfig`` its ``reward``...) has no field of its own that
repeats one of the held config's (recursively), and every config is frozen."""

from __future__ import annotations

import dataclasses
import typing

import pytest

import autophoto  # noqa: F401
from autophoto.aesthetics.loss_ablation import LossAblationConfig
from autophoto.aesthetics.train import TrainConfig
from autophoto.agents.imitation import ImitationConfig
from autophoto.agents.ppo import AgentConfig
from autophoto.env.config import EnvConfig
from autophoto.env.rewards import RewardConfig
from autophoto.evaluation.ablate import AblationConfig

CONFIGS = [EnvConfig, RewardConfig, AgentConfig, ImitationConfig, AblationConfig, TrainConfig, LossAblationConfig]
try:  # the evaluation's config, where there is one
    from autophoto.evaluation.protocol import EvalConfig

    CONFIGS.append(EvalConfig)
except ImportError:
    pass


def _nested(cls) -> dict[str, type]:
    """``{field: dataclass}`` of ``cls``'s fields that hold a config."""
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)
            if isinstance(hints[f.name], type) and dataclasses.is_dataclass(hints[f.name])}


def _all_fields(cls, seen=()) -> set[str]:
    """Every field name of ``cls`` and of the configs it holds, recursively."""
    out = {f.name for f in dataclasses.fields(cls)}
    for sub in _nested(cls).values():
        if sub not in seen:
            out |= _all_fields(sub, (*seen, cls))
    return out


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_no_config_repeats_a_field_of_a_config_it_holds(cls):
    own = {f.name for f in dataclasses.fields(cls)}
    for name, sub in _nested(cls).items():
        repeated = sorted((own - {name}) & _all_fields(sub))
        assert not repeated, f"{cls.__name__} repeats {sub.__name__}'s field(s) {repeated} (use {name}.<field>)"


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_every_config_is_frozen(cls):
    assert cls.__dataclass_params__.frozen, cls.__name__


def test_the_run_configs_hold_the_env_and_no_copy_of_it():
    env_fields = {f.name for f in dataclasses.fields(EnvConfig)} | {f.name for f in dataclasses.fields(RewardConfig)}
    for cls in (AgentConfig, ImitationConfig):
        assert _nested(cls).get("env") is EnvConfig, cls.__name__
        names = {f.name for f in dataclasses.fields(cls)}
        assert not (names & env_fields), (cls.__name__, sorted(names & env_fields))
        assert not [n for n in names if n.endswith("settings")], cls.__name__  # no flat settings bag
    assert _nested(EnvConfig) == {"reward": RewardConfig}
