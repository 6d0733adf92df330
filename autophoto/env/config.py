"""``EnvConfig``: every knob of the photographer's environment, once, with the paper's defaults.

The defaults come from :mod:`autophoto.constants` (the section of the paper is cited there):
N = 2000 views per scene bank (Sec. 6.2), tau from the K = 100 nearest views (Sec. 6.2) or
all views within 2 m (authors' code), a 100-action cap and a scene switch every 250 episodes
(authors' code), 9 actions (5 for the "w/o 10/90 rotation" ablation, Sec. 7.5), the paper's
reward (Sec. 4, :class:`~autophoto.env.rewards.RewardConfig`).

Runtime objects (the scorer, the shared exploration counter zeta, an observer, start states)
are not configuration: they are :class:`~autophoto.env.photo_env.AutoPhotoEnv`'s own arguments.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from ..constants import (
    MAX_EPISODE_ACTIONS,
    N_ACTIONS,
    N_ACTIONS_REDUCED,
    SCENE_SWITCH_EPISODES,
    TAU_K,
    TAU_RADIUS_M,
    VIEW_BANK_SIZE,
)
from ..errors import InputError, InputTypeError
from ..paths import RETIRED_AT  # noqa: F401 - re-exported beside RETIRED
from .ranges import Range
from .rewards import REWARD_RANGES, RewardConfig

MODES = ("train", "eval")
FEATURES = ("multi", "last")
TAU_RULES = ("knn", "radius")
RENDER_MODES = ("rgb_array",)
#: field -> the values it takes (for ``--set`` and its messages; checked in ``__post_init__``)
CHOICES = {"mode": MODES, "features": FEATURES, "n_actions": (N_ACTIONS, N_ACTIONS_REDUCED), "tau_rule": TAU_RULES,
           "render_mode": RENDER_MODES}
#: settings of earlier versions that are gone, each with the one value a stored file (a checkpoint,
#: a card, a results file) may still hold, read as nothing: scenes once had a choice of looks
#: (docs/worlds.md), and the one kept is the only one there is now
RETIRED = {"world": 2}
#: field -> its range, for every numeric field (``reward.<field>``: RewardConfig's); checked in
#: ``__post_init__``, and by ``--set`` as it parses a value (:mod:`autophoto.env.settings`)
RANGES = {"bank_size": Range(2, 100_000, integer=True), "tau_k": Range(1, 100_000, integer=True),
          "tau_radius": Range(0, 100, open_lo=True), "size": Range(8, 4096, integer=True),
          "scene_switch": Range(1, 10**9, integer=True), "max_actions": Range(1, 10_000, integer=True),
          **{f"reward.{k}": r for k, r in REWARD_RANGES.items()}}


@dataclass(frozen=True)
class EnvConfig:
    """The environment's configuration (frozen; ``dataclasses.replace`` or :meth:`replace` for a variant).

    ``split``: a split name (``"apartments/train"``) used when ``scenes`` is None; ``scenes``:
    ``(family, seed)`` pairs (a tuple of tuples once built); ``mode``: ``"train"`` (re-sampled
    low starts, truncation at ``max_actions``) or ``"eval"`` (forced CAPTURE at ``max_actions``);
    ``features``: ``"multi"`` (paper) or ``"last"`` (ablation); ``bank_cache``: a folder for the
    view banks (None: not cached); ``tau_rule``: ``"knn"`` (``tau_k`` nearest) or the radius rule.
    """

    split: str | None = "apartments/train"
    scenes: tuple | None = None
    mode: str = "train"
    features: str = "multi"
    n_actions: int = N_ACTIONS
    reward: RewardConfig = field(default_factory=RewardConfig)
    bank_size: int = VIEW_BANK_SIZE
    bank_cache: str | Path | None = None
    tau_rule: str = "knn"
    tau_k: int = TAU_K
    tau_radius: float = TAU_RADIUS_M
    size: int = 128
    scene_switch: int = SCENE_SWITCH_EPISODES
    max_actions: int = MAX_EPISODE_ACTIONS
    render_mode: str = "rgb_array"
    progress: bool = False

    def __post_init__(self):
        if self.mode not in MODES:
            raise InputError(f"mode must be 'train' or 'eval', got {self.mode!r}")
        if self.features not in FEATURES:
            raise InputError(f"features must be 'multi' (paper) or 'last' (ablation), got {self.features!r}")
        if self.n_actions not in (N_ACTIONS, N_ACTIONS_REDUCED):
            raise InputError(f"n_actions must be {N_ACTIONS} or {N_ACTIONS_REDUCED} (w/o 10/90 rotations), "
                             f"got {self.n_actions!r}")
        if self.tau_rule not in TAU_RULES:
            raise InputError(f"tau_rule must be 'knn' (paper: the K nearest views) or 'radius' (authors' code: "
                             f"views within tau_radius m), got {self.tau_rule!r}")
        if self.render_mode not in RENDER_MODES:
            raise InputError(f"render_mode must be one of {RENDER_MODES}, got {self.render_mode!r}")
        for name, r in RANGES.items():
            if "." not in name:
                r.check(name, getattr(self, name))
        if self.scenes is not None:
            object.__setattr__(self, "scenes", tuple(tuple(s) for s in self.scenes))
        if self.reward is None:
            object.__setattr__(self, "reward", RewardConfig())
        if not isinstance(self.reward, RewardConfig):
            raise InputError(f"reward must be a RewardConfig, got {type(self.reward).__name__}")

    def scene_keys(self) -> list[tuple]:
        """The ``(family, seed)`` scenes: ``scenes`` if given, else every scene of ``split``."""
        from ..world.scenes import split_seeds

        scenes = self.scenes
        if scenes is None:
            if self.split is None:
                raise InputError("give a split (e.g. 'apartments/train') or a list of (family, seed) scenes")
            family, seeds = split_seeds(self.split)
            scenes = [(family, s) for s in seeds]
        if not scenes:
            raise InputError("no scenes")
        return [tuple(s) for s in scenes]

    def replace(self, **changes) -> EnvConfig:
        """A copy with ``changes`` (field names; an unknown name raises TypeError naming the fields)."""
        return build(self, **changes)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))


def build(base: EnvConfig | None = None, **changes) -> EnvConfig:
    """``base`` (default: :class:`EnvConfig`'s defaults) with ``changes``: the legacy keyword
    arguments of ``AutoPhotoEnv`` turned into a config."""
    names = EnvConfig.field_names()
    unknown = sorted(set(changes) - set(names))
    if unknown:
        raise InputTypeError(f"unknown environment option(s) {', '.join(map(repr, unknown))}; EnvConfig's fields are "
                             f"{', '.join(names)}")
    base = base if base is not None else EnvConfig()
    return dataclasses.replace(base, **changes) if changes else base


__all__ = ["EnvConfig", "build", "MODES", "FEATURES", "TAU_RULES", "RENDER_MODES", "CHOICES", "RANGES", "RETIRED", "RETIRED_AT"]
