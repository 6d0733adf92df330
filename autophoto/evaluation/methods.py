"""Methods by name, for the CLI and the notebooks: the learned agents and the baselines."""

from __future__ import annotations

from pathlib import Path

from ..agents.baselines import BASELINES, make_baseline
from ..errors import InputError, MissingFileError
from ..paths import SHIPPED_IMITATION, shipped  # noqa: F401 - re-exported
from .names import canonical_method

LEARNED = ("autophoto", "imitation")
# the baselines that look ahead (probe and undo): the only ones the budget rule changes
PROBING = ("greedy",)
ALL_METHODS = ("autophoto", "random", "rule-of-thirds", "greedy", "keyframe", "imitation")


def known_methods() -> list[str]:
    return list(LEARNED) + [b for b in BASELINES if b not in LEARNED]


def make_method(name: str, agent=None, imitation=None, deterministic: bool = False):
    """``'autophoto'`` (the PPO agent at ``agent``, default: the shipped one), ``'imitation'``
    (the behaviour-cloned policy at ``imitation``, default: the shipped one) or a baseline name."""
    c = canonical_method(name)
    if c == "autophoto":
        from ..agents.ppo import load_agent

        return load_agent(agent, deterministic=deterministic)
    if c == "imitation":
        from ..agents.imitation import ImitationAgent, load_policy
        path = Path(imitation) if imitation is not None else shipped("imitation")
        if not path.exists():
            raise MissingFileError(f"no imitation policy at {path}; make one with `autophoto imitation train "
                                   "--out DIR` or pass --imitation PATH")
        return ImitationAgent(load_policy(path), deterministic=deterministic)
    if c in BASELINES:
        return make_baseline(c)
    raise InputError(f"unknown method {name!r}; known methods: {', '.join(known_methods())}")


def is_learned(name: str) -> bool:
    return canonical_method(name) in LEARNED


__all__ = ["PROBING", "make_method", "known_methods", "is_learned", "ALL_METHODS", "SHIPPED_IMITATION"]
