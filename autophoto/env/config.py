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
#: field -> the values it takes (checked in ``__post_init__``)
CHOICES = {"mode": MODES, "features": FEATURES, "n_actions": (N_ACTIONS, N_ACTIONS_REDUCED), "tau_rule": TAU_RULES,
           "render_mode": RENDER_MODES}
#: settings of earlier versions that are gone, each with the one value a stored file (a checkpoint,
#: a card, a results file) may still hold, read as nothing: scenes once had a choice of looks
#: (docs/worlds.md), and the one kept is the only one there is now
RETIRED = {"world": 2}
#: field -> its range, for every numeric field (``reward.<field>``: RewardConfig's); checked in
#: ``__post_init__``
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
    """a split name (apartments/train) whose every scene is used when scenes is None"""
    scenes: tuple[tuple[str, int], ...] | None = None
    """(family, seed) pairs: the scenes themselves (None: every scene of split)"""
    mode: str = "train"
    """train (re-sampled low starts, truncation at max_actions) or eval (forced CAPTURE at max_actions); set when the env is built"""
    features: str = "multi"
    """multi: the aesthetic model's multi-layer features (paper); last: the last layer only (ablation)"""
    n_actions: int = N_ACTIONS
    """9 (paper) or 5 (the w/o 10/90 rotations ablation)"""
    reward: RewardConfig = field(default_factory=RewardConfig)
    """the reward's terms and constants"""
    bank_size: int = VIEW_BANK_SIZE
    """views per scene in the view bank tau is computed from (paper: 2000)"""
    bank_cache: str | Path | None = None
    """the view banks' folder; set when the env is built"""
    tau_rule: str = "knn"
    """knn: tau from the tau_k nearest views (paper); radius: from the views within tau_radius m (authors' code)"""
    tau_k: int = TAU_K
    """K of the knn rule (paper: 100)"""
    tau_radius: float = TAU_RADIUS_M
    """metres of the radius rule (authors' code: 2)"""
    size: int = 128
    """rendered view side in pixels"""
    scene_switch: int = SCENE_SWITCH_EPISODES
    """episodes between scene switches in training (authors' code: 250)"""
    max_actions: int = MAX_EPISODE_ACTIONS
    """an episode's action cap (authors' code: 100)"""
    render_mode: str = "rgb_array"
    """gymnasium's render mode"""
    progress: bool = False
    """show progress while the view banks are built; set when the env is built"""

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


#: the fields that belong to the moment an environment is built, not to a stored run (a training run's,
#: an imitation run's, an evaluation's): field -> who sets it. A stored config leaves them at their
#: defaults; the code that builds the env sets them (``dataclasses.replace``).
RUNTIME = {"mode": "set when the env is built (training runs in 'train', evaluation and demonstrations in 'eval')",
           "bank_cache": "give the view-bank folder with --bank-cache",
           "progress": "the command shows its progress itself"}
#: the version of the nested form of the stored configs (AgentConfig, ImitationConfig, AblationConfig,
#: EvalConfig): 1 was the flat form of earlier versions (the environment's knobs copied into the
#: config's own fields, the others in a mapping of settings), read by :func:`migrate_flat`
SCHEMA = 2
#: the key under which a flat (schema 1) config held its other environment settings (``{key: value}``);
#: read only by the migrations
FLAT_SETTINGS = "env_settings"
#: where a flat (schema 1) config held a reward switch in a field of its own: its key -> the setting key
FLAT_REWARD = {"score_diff": "reward.score_diff", "exploration": "reward.exploration",
               "time_penalty": "reward.time_penalty"}


def check_stored(cfg: EnvConfig, owner: str) -> None:
    """Refuse an ``owner``'s env with a :data:`RUNTIME` field set (ValueError naming who sets it)."""
    if not isinstance(cfg, EnvConfig):
        raise InputError(f"{owner}.env must be an EnvConfig, got {type(cfg).__name__}")
    default = EnvConfig()
    for name, who in RUNTIME.items():
        if getattr(cfg, name) != getattr(default, name):
            raise InputError(f"{owner}.env.{name}={getattr(cfg, name)!r}: {name} is not part of a stored "
                             f"configuration ({who})")


def env_to_json(cfg: EnvConfig) -> dict:
    """The stored form of an env config: every field but the :data:`RUNTIME` ones, ``reward`` an object."""
    d = dataclasses.asdict(cfg)
    for name in RUNTIME:
        d.pop(name)
    if d["scenes"] is not None:
        d["scenes"] = [list(s) for s in d["scenes"]]
    return d


def env_from_json(d, where: str = "a stored configuration") -> EnvConfig:
    """The env config of :func:`env_to_json` (missing fields take their defaults; a retired
    setting holding its one kept value is dropped, see :func:`autophoto.env.settings.stored`)."""
    from . import settings

    if not isinstance(d, dict):
        raise InputError(f"{where}: env must be an object of EnvConfig's fields, got {type(d).__name__}")
    d = settings.stored(d, where)
    unknown = sorted(set(d) - set(EnvConfig.field_names()) - set(RUNTIME))
    if unknown:
        raise InputError(f"{where}: env has no field(s) {', '.join(unknown)}; EnvConfig's fields are "
                         f"{', '.join(EnvConfig.field_names())}")
    d = {k: v for k, v in d.items() if k not in RUNTIME}
    reward = d.pop("reward", None)
    if isinstance(reward, dict):
        reward = RewardConfig(**reward)
    if d.get("scenes") is not None:
        d["scenes"] = tuple(tuple(s) for s in d["scenes"])
    return EnvConfig(**d, **({"reward": reward} if reward is not None else {}))


def migrate_flat(d: dict, env_keys, base_env: EnvConfig | None = None, where: str = "a stored configuration",
                 derived=()) -> dict:
    """A stored config of the flat form (schema 1, no ``schema`` key) as the nested one (schema
    :data:`SCHEMA`): the environment's settings it held in fields of its own (``env_keys``: its
    keys among ``split``, ``scenes``, ``features``, ... and ``score_diff``, ``exploration``,
    ``time_penalty`` for the reward's switches) and in its mapping of other settings move to
    ``env`` (the env's stored form, :func:`env_to_json`), applied to ``base_env`` (default
    EnvConfig's defaults: the flat form's defaults). An empty ``scenes`` (the flat form's whole
    split) is None; the ``derived`` keys (values the flat form wrote for people, e.g. an agent's
    ``batch_size``) are dropped. A nested config is returned as it is."""
    from . import settings

    d = dict(d)
    if "schema" in d:
        if d["schema"] != SCHEMA:
            raise InputError(f"{where} has schema {d['schema']!r}; this version reads {SCHEMA} (and the flat form)")
        return d
    changes = {}
    for key in env_keys:
        if key in d:
            changes[FLAT_REWARD.get(key, key)] = d.pop(key)
    changes.update(settings.stored(d.pop(FLAT_SETTINGS, None) or {}, where))
    if "scenes" in changes:
        scenes = changes["scenes"]
        changes["scenes"] = tuple(tuple(s) for s in scenes) if scenes else None
    for key in derived:
        d.pop(key, None)
    env = settings.apply(base_env if base_env is not None else EnvConfig(), changes)
    return {"schema": SCHEMA, **d, "env": env_to_json(env)}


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


__all__ = ["EnvConfig", "build", "RUNTIME", "SCHEMA", "check_stored", "env_to_json", "env_from_json", "migrate_flat", "MODES", "FEATURES", "TAU_RULES", "RENDER_MODES", "CHOICES", "RANGES", "RETIRED", "RETIRED_AT"]
