"""The agent's configuration: :class:`AgentConfig` (the PPO recipe, the policy and the training
environment's :class:`~autophoto.env.config.EnvConfig`) and its named presets.

Light to import (no torch): the command line builds its options from these dataclasses.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields, replace

from ..constants import (
    IMITATION_DEMOS_PAPER,
    IMITATION_EPOCHS,
    IMITATION_LR,
    IMITATION_LR_DECAY,
    PPO_CLIP_RANGE,
    PPO_ENT_COEF,
    PPO_GAE_LAMBDA,
    PPO_GAMMA,
    PPO_LEARNING_RATE,
    PPO_MAX_GRAD_NORM,
    PPO_MILESTONES,
    PPO_N_ENVS,
    PPO_N_EPOCHS,
    PPO_N_MINIBATCHES,
    PPO_N_STEPS,
    PPO_TOTAL_STEPS_PAPER,
    PPO_VF_COEF,
)
from ..env.config import EnvConfig
from ..env.ranges import SEED
from ..errors import InputError, InputTypeError
from ..paths import BANK_CACHE


@dataclass(frozen=True)
class AgentConfig:
    """Everything that defines a training run (stored in checkpoints and cards): the PPO recipe,
    the policy, and ``env``, the :class:`~autophoto.env.config.EnvConfig` of the training
    environments (its scenes: ``env.split``'s, or ``env.scenes``; features, actions, reward,
    bank...). The env's runtime fields (mode, bank cache, progress) stay at their defaults: they
    are set when the environments are built (:meth:`env_config`)."""

    preset: str = "cpu"
    """the preset these defaults come from (cpu, paper-cpu, paper)"""
    total_steps: int = 300_000
    """environment steps of the run"""
    n_envs: int = PPO_N_ENVS
    """environments stepped together"""
    n_steps: int = PPO_N_STEPS
    """rollout steps per environment between updates"""
    n_minibatches: int = PPO_N_MINIBATCHES
    """minibatches an update's batch is split into"""
    n_epochs: int = PPO_N_EPOCHS
    """passes over a batch per update"""
    learning_rate: float = PPO_LEARNING_RATE
    """Adam's learning rate"""
    gamma: float = PPO_GAMMA
    """the discount"""
    gae_lambda: float = PPO_GAE_LAMBDA
    """GAE's lambda"""
    ent_coef: float = PPO_ENT_COEF
    """the entropy bonus's weight"""
    clip_range: float = PPO_CLIP_RANGE
    """PPO's clip range"""
    vf_coef: float = PPO_VF_COEF
    """the value loss's weight"""
    max_grad_norm: float = PPO_MAX_GRAD_NORM
    """gradient norm clip"""
    env: EnvConfig = field(default_factory=EnvConfig)
    """the training environments"""
    lstm: bool = True  # False: the "w/o LSTM" ablation (an MLP policy of the same widths)
    seed: int = 0
    """the run's seed"""
    checkpoint_minutes: float = 5.0
    """minutes between training checkpoints (checkpoints/latest.pt)"""
    milestones: tuple[int, ...] = PPO_MILESTONES
    """steps at which a checkpoint is kept (checkpoints/step_N.pt, never overwritten)"""
    # a fine-tune: the training checkpoint (latest.pt, step_N.pt, final.pt of another run) whose
    # policy weights, optimiser state and exploration counter zeta start this run; None: from scratch
    init_from: str | None = None
    # the n_envs environments split over this many env workers (processes, or Ray actors), the
    # learner staying in the training process; 1: all in the training process (autophoto.env.workers)
    env_workers: int = 1

    #: the keys of the flat form (schema 1) that held environment settings (see :meth:`from_json`)
    FLAT_ENV_KEYS = ("split", "scenes", "features", "n_actions", "score_diff", "exploration", "time_penalty",
                     "bank_size", "size", "max_actions")
    #: why a training run refuses a setting of the env's runtime fields (:data:`~autophoto.env.config.RUNTIME`)
    RUNTIME_WHY = {"mode": "training runs in mode 'train' (autophoto evaluate runs in 'eval')",
                   "bank_cache": "give the view-bank folder with --bank-cache",
                   "progress": "training shows its progress itself"}

    def __post_init__(self):
        from ..env.config import check_stored

        check_stored(self.env, "AgentConfig")
        SEED.check("seed", self.seed)
        object.__setattr__(self, "milestones", tuple(self.milestones))
        if self.n_envs < 1 or self.n_steps < 1 or self.total_steps < 1:
            raise InputError("n_envs, n_steps and total_steps must be >= 1")
        from ..env.ranges import check_workers

        check_workers(self.n_envs, self.env_workers)
        if (self.n_envs * self.n_steps) % self.n_minibatches:
            raise InputError(f"n_envs * n_steps = {self.n_envs * self.n_steps} must divide into "
                             f"{self.n_minibatches} minibatches")

    @property
    def batch_size(self) -> int:
        return self.n_envs * self.n_steps // self.n_minibatches

    def scene_keys(self) -> list[tuple[str, int]]:
        return self.env.scene_keys()

    def env_config(self, mode: str = "train", bank_cache=BANK_CACHE, progress: bool = False):
        """``env`` as this run's environments are built: with the runtime fields set."""
        return replace(self.env, mode=mode, bank_cache=bank_cache, progress=progress)

    def with_env(self, changes) -> AgentConfig:
        """A copy whose ``env`` has ``changes``: an :class:`~autophoto.env.config.EnvConfig`
        (the new env), or ``{key: value}`` settings (:mod:`autophoto.env.settings`: ``"tau_k"``,
        ``"reward.score_diff"``...; a ``split`` without ``scenes`` takes the whole split). A
        runtime field (mode, bank_cache, progress) is refused (SettingError, a ValueError)."""
        return replace(self, env=apply_env(self.env, changes, self.RUNTIME_WHY))

    def to_json(self) -> dict:
        """The nested form (schema :data:`~autophoto.env.config.SCHEMA`): every field, ``env``
        its stored form (:func:`~autophoto.env.config.env_to_json`)."""
        from ..env.config import SCHEMA, env_to_json

        d = {"schema": SCHEMA}
        for f in fields(self):
            v = getattr(self, f.name)
            d[f.name] = env_to_json(v) if f.name == "env" else (list(v) if isinstance(v, tuple) else v)
        return d

    @classmethod
    def migrate(cls, d: dict) -> dict:
        """A stored config (``to_json``'s, or the flat form of earlier versions: checkpoints, cards,
        grids) in today's nested form (:func:`autophoto.env.config.migrate_flat`)."""
        from ..env.config import migrate_flat

        return migrate_flat(d, cls.FLAT_ENV_KEYS, where="the agent's configuration", derived=("batch_size",))

    @classmethod
    def from_json(cls, d: dict) -> AgentConfig:
        """The config of :meth:`to_json`, or of a flat (earlier) one migrated (:meth:`migrate`);
        unknown keys are left out, missing ones take their defaults."""
        from ..env.config import env_from_json

        d = cls.migrate(d)
        d = {k: v for k, v in d.items() if k in cls.__dataclass_fields__}
        if "milestones" in d:
            d["milestones"] = tuple(d["milestones"])
        if "env" in d:
            d["env"] = env_from_json(d["env"], "the agent's configuration")
        return cls(**d)


def apply_env(env, changes, why=None):
    """``env`` (an EnvConfig) with ``changes`` (an EnvConfig: it, or ``{key: value}`` settings; see
    :meth:`AgentConfig.with_env`), runtime fields refused (``why``: the reason given for each)."""
    from ..env import settings
    from ..env.config import RUNTIME

    if isinstance(changes, EnvConfig):
        return changes
    changes = dict(changes or {})
    for k in changes:
        if k in RUNTIME:
            raise settings.SettingError(f"env.{k}: {(why or RUNTIME)[k]}")
    if "split" in changes and "scenes" not in changes:
        changes["scenes"] = None  # the whole split
    if "scenes" in changes and not changes["scenes"]:
        changes["scenes"] = None
    return settings.apply(env, changes)


# the paper's run: 1.5 M steps, 8 envs, library-default PPO; for a GPU machine
PAPER = AgentConfig(preset="paper", total_steps=PPO_TOTAL_STEPS_PAPER)
# our 2-core CPU, measured (8 envs, real scorer, 1024-step rollouts): collecting takes ~8.3 s,
# the update 16 s with the paper's 8 minibatches of 128 but 1.3-2.0 s with 2 of 512, so the
# cpu recipe uses minibatches of 512 (same 4 epochs); 400k steps at ~95 steps/s plus the
# one-time view banks of its 32 training scenes (~17 s each) fit in 90 minutes
CPU = AgentConfig(
    preset="cpu",
    total_steps=400_000,
    n_minibatches=2,
    env=EnvConfig(scenes=tuple(("apartments", s) for s in range(32))),
    checkpoint_minutes=5.0,
)
# the paper's scale (Sec. 6.2: every training home, 1.5 M steps) with the cpu recipe's update;
# a milestone every 100k steps besides the authors', each kept for choosing on val
PAPER_CPU = AgentConfig(
    preset="paper-cpu",
    total_steps=PPO_TOTAL_STEPS_PAPER,
    n_minibatches=2,
    milestones=tuple(sorted({*PPO_MILESTONES, *range(100_000, PPO_TOTAL_STEPS_PAPER + 1, 100_000)})),
    checkpoint_minutes=5.0,
)
#: the presets by name (``autophoto train --preset NAME``)
PRESETS = {c.preset: c for c in (PAPER, CPU, PAPER_CPU)}


def preset(name: str, env=None, **overrides) -> AgentConfig:
    """The preset ``name`` with ``overrides`` (AgentConfig fields) and ``env`` (an EnvConfig, or
    ``{key: value}`` environment settings applied to the preset's env: see :meth:`AgentConfig.with_env`)."""
    if name not in PRESETS:
        raise InputError(f"unknown agent preset {name!r}; known presets: {', '.join(PRESETS)}")
    check_overrides(AgentConfig, overrides)
    cfg = replace(PRESETS[name], **overrides)
    return cfg.with_env(env) if env is not None else cfg


def check_overrides(cls, overrides) -> None:
    """Refuse ``overrides`` that are not fields of the config class ``cls`` (a preset's keyword
    arguments), naming those that belong to its env instead."""
    names = {f.name for f in fields(cls)}
    bad = sorted(set(overrides) - names)
    if bad:
        env = [k for k in bad if k in EnvConfig.field_names()]
        hint = f"; {', '.join(env)} belong(s) to the env: pass env={{{env[0]!r}: ...}}" if env else ""
        raise InputTypeError(f"{cls.__name__} has no field(s) {', '.join(bad)}{hint}")


# -- the imitation baseline's run ---------------------------------------------------------------
DEFAULT_MAX_MOVES = 40  # Greedy rarely needs more than ~15 moves to reach its local maximum


def _demo_env():
    return EnvConfig(scenes=tuple(("apartments", s) for s in range(32)))  # the cpu agent's 32 training scenes


@dataclass(frozen=True)
class ImitationConfig:
    """Everything that defines an imitation run (stored in the card): the demonstrations, the
    behaviour cloning, and ``env``, the :class:`~autophoto.env.config.EnvConfig` the
    demonstrations are recorded in (its runtime fields, mode 'eval' among them, are set when it
    is built: :meth:`env_config`)."""

    preset: str = "cpu"
    """the preset these defaults come from (cpu, paper)"""
    n_demos: int = 2000
    """Greedy demonstrations that beat tau to record"""
    env: EnvConfig = field(default_factory=_demo_env)
    """the environment the demonstrations are recorded in"""
    seed: int = 0
    """the seed of the demonstrations' starts and of the training"""
    max_moves: int = DEFAULT_MAX_MOVES
    """moves a demonstration may take"""
    epochs: int = IMITATION_EPOCHS
    """behaviour cloning's epochs"""
    lr: float = IMITATION_LR
    """behaviour cloning's learning rate"""
    decay: float = IMITATION_LR_DECAY
    """its learning rate's decay per epoch"""
    batch_size: int = 64
    """behaviour cloning's minibatch size"""
    val_fraction: float = 0.1
    """share of the demonstrations held out for validation"""

    #: the keys of the flat form (schema 1) that held environment settings (see :meth:`from_json`)
    FLAT_ENV_KEYS = ("scenes", "features", "bank_size", "size")
    #: why the recipe refuses a setting of the env's runtime fields (:data:`~autophoto.env.config.RUNTIME`)
    RUNTIME_WHY = {"mode": "demonstrations are recorded in mode 'eval'",
                   "bank_cache": "give the view-bank folder with --bank-cache",
                   "progress": "the recipe shows progress itself"}

    def __post_init__(self):
        from ..env.config import check_stored

        check_stored(self.env, "ImitationConfig")
        SEED.check("seed", self.seed)

    def scene_keys(self) -> list[tuple[str, int]]:
        return self.env.scene_keys()

    def env_config(self, bank_cache=BANK_CACHE, progress: bool = True):
        """``env`` as the demonstrations' env is built: mode 'eval', the bank cache, progress."""
        return replace(self.env, mode="eval", bank_cache=bank_cache, progress=progress)

    def with_env(self, changes) -> ImitationConfig:
        """A copy whose ``env`` has ``changes`` (an EnvConfig or ``{key: value}`` settings; see
        :meth:`autophoto.agents.ppo.AgentConfig.with_env`)."""
        return replace(self, env=apply_env(self.env, changes, self.RUNTIME_WHY))

    def to_json(self) -> dict:
        from ..env.config import SCHEMA, env_to_json

        d = {"schema": SCHEMA}
        for f in fields(self):
            v = getattr(self, f.name)
            d[f.name] = env_to_json(v) if f.name == "env" else v
        return json.loads(json.dumps(d))

    @classmethod
    def migrate(cls, d: dict) -> dict:
        """A stored config (``to_json``'s, or the flat form of earlier versions) in today's nested
        form (:func:`autophoto.env.config.migrate_flat`; the flat form's default scenes were the
        32 of the cpu preset, an empty list the whole apartments/train split)."""
        from ..env.config import migrate_flat

        return migrate_flat(d, cls.FLAT_ENV_KEYS, base_env=_demo_env(), where="the imitation run's configuration")

    @classmethod
    def from_json(cls, d: dict) -> ImitationConfig:
        """The config of :meth:`to_json` (a flat one of earlier versions migrated: :meth:`migrate`;
        unknown keys are left out, missing ones take their defaults)."""
        from ..env.config import env_from_json

        d = cls.migrate(d)
        d = {k: v for k, v in d.items() if k in cls.__dataclass_fields__}
        if "env" in d:
            d["env"] = env_from_json(d["env"], "the imitation run's configuration")
        return cls(**d)


IMITATION_PRESETS = {
    # the paper: 17K demonstrations of the training scenes (our whole apartments/train split)
    "paper": ImitationConfig(preset="paper", n_demos=IMITATION_DEMOS_PAPER, env=_demo_env().replace(scenes=None)),
    # our 2-core CPU: measured 0.31 s per kept demonstration with the shipped scorer at 128 px on
    # one thread (scene load included; Greedy's paths are short, ~4 moves), so 2000 fit in ~10
    # minutes, plus the view banks of scenes not yet cached (~17 s each; the same 32 scenes as
    # the cpu agent, whose banks are shared when the scorer is the same); 50 epochs of BC on
    # ~10K steps take a minute or two
    "cpu": ImitationConfig(preset="cpu"),
}
