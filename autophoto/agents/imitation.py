"""The paper's Imitation Learning baseline (Sec. 6.2): behaviour cloning of Greedy's paths.

Paper, Sec. 6.2: demonstrations are sampled paths that lead to a local aesthetic maximum; only
those whose captured view beats the threshold tau of its region are kept; the policy has the
agent's architecture without the critic; 17K demonstrations from the training scenes, Adam with
learning rate 1e-4, exponential learning-rate decay 0.95, 50 epochs.

What we built, and the choices the paper leaves open:

* **Demonstrations** (:func:`generate_demos`): from seeded random start poses of the training
  scenes, :class:`~autophoto.agents.baselines.Greedy` (budget rule ``'moves'``, at most
  ``max_moves`` = 40 effective moves, below the env's cap of 100) climbs to a local maximum of
  the aesthetic score over one-move neighbours and captures. A recording proxy of the env
  stores the observation (the aesthetic features of the current view) before each effective
  move and before the final CAPTURE, with the action taken. A demonstration is kept only when
  Greedy stopped at a local maximum (not at the move limit) *and* the captured view beats tau
  (``info['success']``). Greedy's probes (look-aheads) are not part of the demonstration: the
  imitator sees only the path. The kept demonstrations are spread evenly over the scenes (a
  quota per scene, scenes visited in order so that each scene's renderer and view bank are
  loaded once); the start pose of attempt ``k`` on scene ``j`` comes from
  ``np.random.default_rng([seed, j, k])``, so generation is reproducible and resumable. Views
  come from a :class:`~autophoto.env.vector.BatchedAutoPhotoVecEnv` of one sub-environment:
  its pose cache makes each view rendered and scored once, and the recorder scores the (up to
  8) neighbours of a pose in one batched forward before Greedy probes them one by one.
* **Policy** (:class:`BCPolicy`): the agent's actor path, features -> FC 512 -> LSTM 256 ->
  FC 256 -> FC 256 -> FC 128 -> 9 logits, tanh after every FC (as :mod:`autophoto.agents.ppo`;
  no critic). PyTorch's default initialisation.
* **Training** (:func:`train_bc`): cross-entropy over every step of whole demonstrations
  (padded to the longest of a minibatch of 64 sequences, padding masked), Adam, ExponentialLR
  stepped once per epoch. 10 % of the demonstrations (by episode, seeded) are held out for
  validation loss and accuracy. The final epoch's weights are the result (the paper: "50 epochs
  sufficient"). Checkpoints each epoch; a resumed run continues bitwise (model, optimiser,
  scheduler, epoch, shuffling generator).
* **Acting** (:class:`ImitationAgent`): a :class:`~autophoto.agents.ppo.PPOAgent` whose ``act``
  runs the BC policy, so evaluation treats both learned agents alike (``run_episode``,
  ``run_vec``, the LSTM state and ``episode_start`` handled the same way). The paper does not
  say whether the imitator acts greedily. We sample from the softmax by default
  (``deterministic=False``), as the PPO agent is evaluated: an argmax BC policy can fall into a
  loop (e.g. left 10 / right 10 forever) that only the env's 100-action cap ends, while its
  demonstrations never loop. ``deterministic=True`` takes the argmax (CLI ``--deterministic``).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from .._io import atomic_write as _atomic_write
from ..cards import plain_json, read_card, verify_artifact
from ..cards import ship as ship_artifact
from ..constants import (
    CAPTURE_ACTION,
    IMITATION_EPOCHS,
    IMITATION_LR,
    IMITATION_LR_DECAY,
    MAX_EPISODE_ACTIONS,
    N_ACTIONS,
    POLICY_HEAD,
    POLICY_LSTM,
    POLICY_PRE_LSTM,
    POLICY_TRUNK,
    VIEW_BANK_SIZE,
)
from ..env.config import EnvConfig
from ..errors import InputError, InputTypeError, MissingFileError, OperationError, load_error
from ..paths import BANK_CACHE
from ..runs import RunDir, check_config
from ..versions import versions
from .ppo import CheckpointError, PPOAgent

DEMOS_FORMAT = "autophoto-demos-v1"
POLICY_FORMAT = "autophoto-bc-policy-v1"
TRAIN_FORMAT = "autophoto-bc-train-v1"
MAX_ATTEMPTS_FACTOR = 20  # give up after 20 x the demonstrations asked for (per scene)
CHECKPOINT_EVERY = 250  # demonstrations between partial saves of a generation
from .config import DEFAULT_MAX_MOVES, IMITATION_PRESETS, ImitationConfig  # noqa: E402,F401 - re-exported

BC_CHECKPOINT = "bc_checkpoint.pt"  # behaviour cloning's checkpoint in its out folder


# --- small helpers --------------------------------------------------------------------------
def _json_clean(obj, what: str = "card"):
    """``obj`` as plain JSON values (tuples become lists; no NaN); TypeError when not serialisable."""
    return plain_json(obj, what, allow_nan=False)


def _scene_keys(scenes) -> list[tuple[str, int]]:
    if isinstance(scenes, str):
        from ..world.scenes import split_seeds

        family, seeds = split_seeds(scenes)
        return [(family, int(s)) for s in seeds]
    keys = [(str(f), int(s)) for f, s in scenes]
    if not keys:
        raise InputError("no scenes: give a split name such as 'apartments/train' or (family, seed) pairs")
    if len(set(keys)) != len(keys):
        raise InputError(f"scenes repeat: {keys}")
    return keys


# --- demonstrations -------------------------------------------------------------------------
_DEMO_ARRAYS = ("obs", "actions", "scores", "offsets", "scene_family", "scene_seed", "scene_index", "start_pose",
                "final_pose", "start_score", "final_score", "tau", "attempts")


@dataclass
class Demos:
    """Demonstrations, concatenated: step arrays ``obs`` (S, D) float16 (the observation before
    each action), ``actions`` (S,) int64, ``scores`` (S,) float32 (the score of that view);
    ``offsets`` (n + 1,) int64 (demo i is steps ``offsets[i]:offsets[i+1]``, its last action
    CAPTURE); per-demo ``scene_family``, ``scene_seed``, ``scene_index`` (into
    ``info['config']['scenes']``), ``start_pose`` / ``final_pose`` (n, 3) (x, y, yaw),
    ``start_score``, ``final_score``, ``tau``; ``attempts`` (n_scenes,) the starts tried per
    scene; ``info``: the generation's config, ``complete``, ``wall_s``."""

    obs: np.ndarray
    actions: np.ndarray
    scores: np.ndarray
    offsets: np.ndarray
    scene_family: np.ndarray
    scene_seed: np.ndarray
    scene_index: np.ndarray
    start_pose: np.ndarray
    final_pose: np.ndarray
    start_score: np.ndarray
    final_score: np.ndarray
    tau: np.ndarray
    attempts: np.ndarray
    info: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.offsets) - 1

    @property
    def lengths(self) -> np.ndarray:
        return np.diff(self.offsets)

    @property
    def obs_dim(self) -> int:
        return int(self.obs.shape[1])

    @property
    def n_steps(self) -> int:
        return int(self.offsets[-1])

    def episode(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(obs (L, D) float16, actions (L,))`` of demonstration ``i``."""
        a, b = int(self.offsets[i]), int(self.offsets[i + 1])
        return self.obs[a:b], self.actions[a:b]

    @classmethod
    def empty(cls, obs_dim: int, n_scenes: int, info: dict | None = None) -> Demos:
        return cls(obs=np.zeros((0, obs_dim), np.float16), actions=np.zeros(0, np.int64),
                   scores=np.zeros(0, np.float32), offsets=np.zeros(1, np.int64),
                   scene_family=np.zeros(0, dtype="<U16"), scene_seed=np.zeros(0, np.int64),
                   scene_index=np.zeros(0, np.int64), start_pose=np.zeros((0, 3)), final_pose=np.zeros((0, 3)),
                   start_score=np.zeros(0), final_score=np.zeros(0), tau=np.zeros(0),
                   attempts=np.zeros(n_scenes, np.int64), info=dict(info or {}))

    @classmethod
    def from_episodes(cls, episodes: list[dict], obs_dim: int, attempts, info: dict | None = None) -> Demos:
        """From recorded episodes (dicts: obs, actions, scores, family, seed, scene_index,
        start_pose, final_pose, start_score, final_score, tau)."""
        if not episodes:
            return cls.empty(obs_dim, len(attempts), info)
        lengths = [len(e["actions"]) for e in episodes]
        return cls(
            obs=np.concatenate([np.asarray(e["obs"], np.float32) for e in episodes]).astype(np.float16),
            actions=np.concatenate([np.asarray(e["actions"], np.int64) for e in episodes]),
            scores=np.concatenate([np.asarray(e["scores"], np.float32) for e in episodes]),
            offsets=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
            scene_family=np.array([e["family"] for e in episodes], dtype="<U16"),
            scene_seed=np.array([e["seed"] for e in episodes], np.int64),
            scene_index=np.array([e["scene_index"] for e in episodes], np.int64),
            start_pose=np.array([tuple(e["start_pose"]) for e in episodes], np.float64),
            final_pose=np.array([tuple(e["final_pose"]) for e in episodes], np.float64),
            start_score=np.array([e["start_score"] for e in episodes], np.float64),
            final_score=np.array([e["final_score"] for e in episodes], np.float64),
            tau=np.array([e["tau"] for e in episodes], np.float64),
            attempts=np.asarray(attempts, np.int64).copy(), info=dict(info or {}))

    def to_episodes(self) -> list[dict]:
        out = []
        for i in range(len(self)):
            a, b = int(self.offsets[i]), int(self.offsets[i + 1])
            out.append(dict(obs=self.obs[a:b], actions=self.actions[a:b], scores=self.scores[a:b],
                            family=str(self.scene_family[i]), seed=int(self.scene_seed[i]),
                            scene_index=int(self.scene_index[i]), start_pose=tuple(self.start_pose[i]),
                            final_pose=tuple(self.final_pose[i]), start_score=float(self.start_score[i]),
                            final_score=float(self.final_score[i]), tau=float(self.tau[i])))
        return out

    def fingerprint(self) -> str:
        """A short sha256 of the steps (observations, actions, offsets)."""
        h = hashlib.sha256()
        for arr in (self.offsets, self.actions, self.obs):
            a = np.ascontiguousarray(arr)
            h.update(f"{a.dtype}|{a.shape}|".encode())
            h.update(memoryview(a).cast("B"))
        return h.hexdigest()[:16]

    def save(self, path) -> Path:
        """Write an (uncompressed) ``.npz`` atomically; readable with ``allow_pickle=False``."""
        arrays = {k: np.asarray(getattr(self, k)) for k in _DEMO_ARRAYS}
        arrays["meta"] = np.array(json.dumps({"format": DEMOS_FORMAT, **_json_clean(self.info, "demos info")}))
        return _atomic_write(Path(path), lambda f: np.savez(f, **arrays))

    @classmethod
    def load(cls, path) -> Demos:
        path = Path(path)
        if not path.is_file():
            raise MissingFileError(f"no demonstrations at {path}; make them with "
                                   "autophoto.agents.imitation.generate_demos(..., out=PATH)")
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
            meta = json.loads(str(data.pop("meta")))
        except Exception as e:  # truncated zip, random bytes, bad JSON ...
            raise InputError(f"{path} is not an autophoto demonstrations file or is corrupt "
                             f"({type(e).__name__}: {e}); delete it and generate it again") from e
        fmt = meta.get("format") if isinstance(meta, dict) else None
        if fmt != DEMOS_FORMAT:
            raise InputError(f"{path} has format {fmt!r}, expected {DEMOS_FORMAT!r}")
        missing = [k for k in _DEMO_ARRAYS if k not in data]
        if missing:
            raise InputError(f"{path} is corrupt: missing arrays {missing}")
        meta.pop("format")
        d = cls(**{k: data[k] for k in _DEMO_ARRAYS}, info=meta)
        n, s = len(d), len(d.actions)
        ok = (d.obs.ndim == 2 and len(d.obs) == s and len(d.scores) == s and d.offsets.ndim == 1 and n >= 0
              and d.offsets[0] == 0 and d.offsets[-1] == s and np.all(np.diff(d.offsets) >= 1)
              and all(len(getattr(d, k)) == n for k in ("scene_family", "scene_seed", "scene_index", "start_pose",
                                                        "final_pose", "start_score", "final_score", "tau")))
        if not ok:
            raise InputError(f"{path} is corrupt: inconsistent array shapes")
        return d


class _Recorder:
    """A proxy of an ``AutoPhotoEnv`` that records ``(observation before, action)`` of every
    ``step`` (effective moves and the final CAPTURE); ``peek`` is passed through (not recorded),
    after scoring all neighbours of the current pose in one batched, cached forward."""

    def __init__(self, env, vec=None, movement: tuple = ()):
        self.env, self.vec, self.movement = env, vec, tuple(movement)
        self.obs, self.actions, self.scores = [], [], []
        self._prefetched = None

    def __getattr__(self, name):
        return getattr(self.env, name)

    def step(self, action):
        self.obs.append(np.array(self.env.obs, dtype=np.float32, copy=True))
        self.actions.append(int(action))
        self.scores.append(float(self.env.phi))
        return self.env.step(action)

    def peek(self, action):
        env = self.env
        if self.vec is not None and self._prefetched != env.pose:
            env.prefetch(self.movement)  # the vector env's observer fills the shared cache
            self._prefetched = env.pose
        return env.peek(action)


# EnvConfig fields a demonstration file records by themselves (or that do not change a demonstration)
_DEMO_ENV_OWN = ("split", "scenes", "mode", "bank_cache", "progress", "render_mode", "bank_size", "size", "features",
                 "n_actions")


def _demo_config(keys, n_demos, seed, max_moves, scorer_hash, env) -> dict:
    from ..env import settings

    config = {"scenes": [[f, s] for f, s in keys], "n_demos": int(n_demos), "seed": int(seed),
              "bank_size": int(env.bank_size), "size": int(env.size), "max_moves": int(max_moves),
              "features": env.features, "scorer": scorer_hash, "n_actions": int(env.n_actions),
              "require_local_max": True, "demonstrator": "greedy", "budget_rule": "moves"}
    other = settings.changes(env, exclude=_DEMO_ENV_OWN)  # e.g. another tau rule: other demonstrations
    if other:
        config["env"] = other
    return config


def demo_env_config(scenes, bank_cache=BANK_CACHE, bank_size: int = VIEW_BANK_SIZE, size: int = 128,
                    features: str = "multi", progress: bool = True, **settings):
    """The :class:`~autophoto.env.config.EnvConfig` demonstrations are recorded in: ``scenes``,
    ``mode='eval'`` (no re-sampled starts; the env's cap of 100 actions), the given knobs and any
    other EnvConfig ``settings`` (see :mod:`autophoto.env.settings`)."""
    from ..env import settings as env_keys

    base = EnvConfig(scenes=tuple(_scene_keys(scenes)), mode="eval", features=features, bank_size=int(bank_size),
                     bank_cache=bank_cache, size=int(size), max_actions=MAX_EPISODE_ACTIONS, progress=progress)
    return env_keys.apply(base, settings)


def _quotas(n: int, k: int) -> list[int]:
    return [n // k + (1 if j < n % k else 0) for j in range(k)]


def generate_demos(scenes, n_demos: int, scorer=None, seed: int = 0, bank_cache=BANK_CACHE,
                   bank_size: int = VIEW_BANK_SIZE, size: int = 128, max_moves: int = DEFAULT_MAX_MOVES, out=None,
                   progress: bool = True, features: str = "multi", checkpoint_every: int = CHECKPOINT_EVERY,
                   batch_probes: bool = True, env=None) -> Demos:
    """Greedy's successful paths to a local maximum on ``scenes`` (a split name or
    ``(family, seed)`` pairs), ``n_demos`` of them spread evenly over the scenes.

    The environment is ``env`` (an :class:`~autophoto.env.config.EnvConfig`, e.g.
    :meth:`ImitationConfig.env_config`; its mode is always ``'eval'``, and ``scenes`` may then be
    None), or else the one :func:`demo_env_config` builds from ``scenes``, ``bank_cache``,
    ``bank_size``, ``size``, ``features`` and ``progress`` (which ``env`` replaces).

    With ``out`` (an ``.npz`` path): a finished file made with the same arguments is loaded and
    returned; otherwise partial results go to ``<out stem>.partial.npz`` every
    ``checkpoint_every`` demonstrations (and on Ctrl-C) and a later call with the same
    arguments resumes from them; a file made with other arguments is refused. Raises
    RuntimeError when a scene has given fewer than its quota after 20 x quota attempts."""
    from ..env.photo_env import default_scorer
    from ..env.vector import BatchedAutoPhotoVecEnv
    from .baselines import Greedy, movement_actions
    from .common import Budget

    if isinstance(n_demos, bool) or not isinstance(n_demos, (int, np.integer)) or n_demos < 1:
        raise InputError(f"n_demos must be an integer >= 1, got {n_demos!r}")
    if isinstance(max_moves, bool) or not isinstance(max_moves, (int, np.integer)) or max_moves < 1:
        raise InputError(f"max_moves must be an integer >= 1, got {max_moves!r}")
    if env is None:
        env_cfg = demo_env_config(scenes, bank_cache=bank_cache, bank_size=bank_size, size=size, features=features,
                                  progress=progress)
    else:
        env_cfg = env.replace(mode="eval", **({"scenes": tuple(_scene_keys(scenes))} if scenes is not None else {}))
    if max_moves >= env_cfg.max_actions:
        raise InputError(f"max_moves {max_moves} must stay below the env's cap of {env_cfg.max_actions} actions")
    keys = [tuple(k) for k in env_cfg.scene_keys()]
    scorer = scorer if scorer is not None else default_scorer()
    obs_dim = int(scorer.model.feature_dim(env_cfg.features))
    config = _demo_config(keys, n_demos, seed, max_moves, scorer.hash, env_cfg)
    out = Path(out) if out is not None else None
    partial = out.with_name(out.stem + ".partial.npz") if out is not None else None

    def check(d: Demos, where: Path):
        check_config(d.info.get("config", {}), config, where=str(where), made_with="other arguments",
                     hint="use another out path or delete the file to start over")

    if out is not None and out.exists():
        done = Demos.load(out)
        check(done, out)
        if done.info.get("complete"):
            return done
    episodes, attempts, wall0 = [], np.zeros(len(keys), np.int64), 0.0
    if partial is not None and partial.exists():
        part = Demos.load(partial)
        check(part, partial)
        episodes, attempts, wall0 = part.to_episodes(), part.attempts.astype(np.int64).copy(), float(
            part.info.get("wall_s", 0.0))

    quotas = _quotas(int(n_demos), len(keys))
    kept = np.bincount([e["scene_index"] for e in episodes], minlength=len(keys)).astype(np.int64)
    t0 = time.monotonic()
    last_saved = len(episodes)

    def snapshot(complete: bool) -> Demos:
        info = {"config": config, "complete": complete, "wall_s": wall0 + time.monotonic() - t0,
                "attempts_total": int(attempts.sum())}
        return Demos.from_episodes(episodes, obs_dim, attempts, info)

    from .._progress import tqdm

    vec = BatchedAutoPhotoVecEnv(1, scorer=scorer, config=env_cfg)
    env = vec.envs[0]
    greedy = Greedy()
    movement = tuple(movement_actions(int(env.action_space.n)))
    bar = tqdm(total=int(n_demos), initial=len(episodes), desc="demonstrations", unit="demo", disable=not progress)
    try:
        for j, key in enumerate(keys):
            if kept[j] >= quotas[j]:
                continue
            vec.cache.clear()  # views of other scenes never come back
            env.load_scene(j)
            cap = MAX_ATTEMPTS_FACTOR * quotas[j]
            while kept[j] < quotas[j]:
                if attempts[j] >= cap:
                    if partial is not None:
                        snapshot(False).save(partial)
                    raise OperationError(
                        f"scene {key[0]}/{key[1]}: only {int(kept[j])} of its {quotas[j]} demonstrations beat tau "
                        f"at a local maximum after {int(attempts[j])} attempts (cap {MAX_ATTEMPTS_FACTOR} x quota); "
                        f"{len(episodes)} of {n_demos} demonstrations found in all")
                rng = np.random.default_rng([int(seed), j, int(attempts[j])])
                pose = env.nav.sample_pose(rng)
                env.set_start_states([{"scene": key, "pose": pose}])
                env.reset()
                rec = _Recorder(env, vec if batch_probes else None, movement)
                info = greedy.run_episode(rec, Budget("moves", int(max_moves)), rng)
                attempts[j] += 1  # counted once finished: an interrupted attempt is redone on resume
                if not (info["success"] and info["greedy_local_max"]):
                    continue
                assert rec.actions[-1] == CAPTURE_ACTION
                episodes.append(dict(obs=np.stack(rec.obs), actions=rec.actions, scores=rec.scores,
                                     family=key[0], seed=key[1], scene_index=j, start_pose=tuple(pose),
                                     final_pose=tuple(info["final_pose"]), start_score=float(info["start_score"]),
                                     final_score=float(info["final_score"]), tau=float(info["tau"])))
                kept[j] += 1
                bar.update(1)
                bar.set_postfix(success=f"{len(episodes) / max(int(attempts.sum()), 1):.2f}", refresh=False)
                if partial is not None and len(episodes) - last_saved >= checkpoint_every:
                    snapshot(False).save(partial)
                    last_saved = len(episodes)
    except KeyboardInterrupt:
        if partial is not None:
            snapshot(False).save(partial)
        raise
    finally:
        bar.close()
        vec.close()
    demos = snapshot(True)
    if out is not None:
        demos.save(out)
        if partial.exists():
            partial.unlink()
    return demos


# --- the policy -----------------------------------------------------------------------------
class BCPolicy(nn.Module):
    """The agent's actor without the critic: obs -> FC 512 -> LSTM 256 -> FC 256 -> FC 256 ->
    FC 128 -> ``n_actions`` logits (tanh after every FC but the last)."""

    def __init__(self, obs_dim: int, n_actions: int = N_ACTIONS):
        super().__init__()
        if int(obs_dim) < 1 or int(n_actions) < 2:
            raise InputError(f"obs_dim must be >= 1 and n_actions >= 2, got {obs_dim}, {n_actions}")
        self.obs_dim, self.n_actions = int(obs_dim), int(n_actions)
        self.pre = nn.Sequential(nn.Linear(self.obs_dim, POLICY_PRE_LSTM), nn.Tanh())
        self.lstm = nn.LSTM(POLICY_PRE_LSTM, POLICY_LSTM, batch_first=True)
        layers, width = [], POLICY_LSTM
        for w in (*POLICY_TRUNK, POLICY_HEAD):
            layers += [nn.Linear(width, w), nn.Tanh()]
            width = w
        self.mlp = nn.Sequential(*layers)
        self.action_net = nn.Linear(width, self.n_actions)
        self.card = None

    def forward(self, obs_seq: torch.Tensor, lengths=None, state=None, mask=None):
        """``(logits (B, T, n_actions), (h, c))`` of ``obs_seq`` (B, T, D). ``lengths`` (B,) (or a
        prefix ``mask`` (B, T)) marks the valid steps: the returned state is each sequence's
        state after its last valid step; logits of padded steps are meaningless (mask them)."""
        if obs_seq.dim() != 3 or obs_seq.shape[-1] != self.obs_dim:
            raise InputError(f"expected observations of shape (B, T, {self.obs_dim}), got {tuple(obs_seq.shape)}")
        b, t, _ = obs_seq.shape
        if mask is not None:
            mask = torch.as_tensor(mask, dtype=torch.bool)
            ln = mask.sum(1)
            if mask.shape != (b, t) or not torch.equal(mask, torch.arange(t)[None] < ln[:, None]):
                raise InputError("mask must be (B, T) with the valid steps first (a prefix per sequence)")
            lengths = ln if lengths is None else lengths
        x = self.pre(obs_seq)
        if lengths is None:
            out, state = self.lstm(x, state)
        else:
            lengths = torch.as_tensor(lengths, dtype=torch.int64).cpu()
            if lengths.shape != (b,) or int(lengths.min()) < 1 or int(lengths.max()) > t:
                raise InputError(f"lengths must be (B,) = ({b},) values in 1..{t}, got {lengths.tolist()}")
            packed = nn.utils.rnn.pack_padded_sequence(x, lengths, batch_first=True, enforce_sorted=False)
            out, state = self.lstm(packed, state)
            out, _ = nn.utils.rnn.pad_packed_sequence(out, batch_first=True, total_length=t)
        return self.action_net(self.mlp(out)), state

    def initial_state(self, n: int, device=None):
        z = torch.zeros(1, n, POLICY_LSTM, device=device)
        return z, z.clone()

    def step(self, obs: torch.Tensor, state=None, episode_start=None):
        """One step of N environments: ``(logits (N, n_actions), state)``; the state of an env
        whose ``episode_start`` is True is reset to zeros first (None: all zeros)."""
        obs = torch.as_tensor(obs, dtype=torch.float32)
        if obs.dim() != 2:
            raise InputError(f"expected observations of shape (N, {self.obs_dim}), got {tuple(obs.shape)}")
        n = obs.shape[0]
        if state is None:
            state = self.initial_state(n, obs.device)
        elif episode_start is not None:
            keep = (~torch.as_tensor(np.asarray(episode_start, dtype=bool))).to(obs.device, torch.float32)
            state = tuple(s * keep[None, :, None] for s in state)
        logits, state = self.forward(obs[:, None], state=state)
        return logits[:, 0], state


def sequence_loss(logits: torch.Tensor, targets: torch.Tensor, lengths) -> tuple[torch.Tensor, int, int]:
    """``(mean cross-entropy over the valid steps, correct argmax predictions, valid steps)``;
    padded steps (``t >= lengths[b]``) do not count."""
    t = logits.shape[1]
    lengths = torch.as_tensor(lengths, dtype=torch.int64, device=logits.device)
    mask = torch.arange(t, device=logits.device)[None] < lengths[:, None]
    lg, tg = logits[mask], targets[mask]
    loss = F.cross_entropy(lg, tg, reduction="mean")
    return loss, int((lg.argmax(-1) == tg).sum()), int(mask.sum())


def pad_batch(demos: Demos, idx) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``(obs (B, T, D) float32, actions (B, T) int64, lengths (B,))`` of demos ``idx``, zero-padded."""
    idx = np.asarray(idx, dtype=np.int64)
    lens = demos.lengths[idx]
    t = int(lens.max())
    obs = np.zeros((len(idx), t, demos.obs_dim), np.float32)
    act = np.zeros((len(idx), t), np.int64)
    for r, i in enumerate(idx):
        o, a = demos.episode(int(i))
        obs[r, : len(a)] = o
        act[r, : len(a)] = a
    return torch.from_numpy(obs), torch.from_numpy(act), torch.from_numpy(lens.astype(np.int64))


@torch.no_grad()
def evaluate_bc(policy: BCPolicy, demos: Demos, idx, batch_size: int = 64) -> dict:
    """Step-weighted cross-entropy and accuracy of ``policy`` on demos ``idx`` (None if empty)."""
    idx = np.asarray(idx, dtype=np.int64)
    if len(idx) == 0:
        return {"loss": None, "accuracy": None, "steps": 0}
    was = policy.training
    policy.eval()
    tot, correct, steps = 0.0, 0, 0
    dev = next(policy.parameters()).device
    for b in range(0, len(idx), batch_size):
        obs, act, lens = pad_batch(demos, idx[b:b + batch_size])
        logits, _ = policy(obs.to(dev), lens)
        loss, c, n = sequence_loss(logits, act.to(dev), lens)
        tot, correct, steps = tot + loss.item() * n, correct + c, steps + n
    policy.train(was)
    return {"loss": tot / steps, "accuracy": correct / steps, "steps": steps}


def split_demos(n: int, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``(train, val)`` demo indices: a seeded permutation, ``round(val_fraction * n)`` held out
    (at least one when ``val_fraction > 0`` and n >= 2, never all)."""
    if not 0.0 <= float(val_fraction) < 1.0:
        raise InputError(f"val_fraction must be in [0, 1), got {val_fraction!r}")
    perm = np.random.default_rng([int(seed), 7]).permutation(n)
    n_val = 0 if val_fraction == 0 or n < 2 else min(n - 1, max(1, int(round(val_fraction * n))))
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


def _save_train_checkpoint(path: Path, payload: dict) -> None:
    _atomic_write(path, lambda f: torch.save(payload, f))


def train_bc(demos: Demos, epochs: int = IMITATION_EPOCHS, lr: float = IMITATION_LR,
             decay: float = IMITATION_LR_DECAY, batch_size: int = 64, seed: int = 0, val_fraction: float = 0.1,
             progress: bool = True, out=None, resume: bool = False, device: str = "cpu",
             n_actions: int | None = None, overwrite: bool = False) -> tuple[BCPolicy, list[dict]]:
    """Behaviour cloning: ``(policy in eval mode, log)``; ``log`` has one dict per epoch (epoch,
    lr, train_loss, train_accuracy, val_loss, val_accuracy, seconds).

    With ``out`` (a folder, opened as a :class:`autophoto.runs.RunDir`), ``out/bc_checkpoint.pt``
    is written atomically after every epoch; ``resume=True`` continues it exactly (an existing
    checkpoint without ``resume`` or ``overwrite`` is an error, as is resuming with other data or
    hyper-parameters; ``epochs`` may grow); ``overwrite=True`` deletes it first."""
    from .._progress import tqdm

    if len(demos) < 1:
        raise InputError("no demonstrations to train on")
    if isinstance(epochs, bool) or not isinstance(epochs, (int, np.integer)) or epochs < 0:
        raise InputError(f"epochs must be an integer >= 0, got {epochs!r}")
    if batch_size < 1 or lr <= 0 or not 0 < decay <= 1:
        raise InputError(f"need batch_size >= 1, lr > 0 and 0 < decay <= 1, got {batch_size}, {lr}, {decay}")
    n_actions = int(n_actions or demos.info.get("config", {}).get("n_actions", N_ACTIONS))
    if demos.actions.min() < 0 or demos.actions.max() >= n_actions:
        raise InputError(f"demonstration actions must lie in 0..{n_actions - 1}")
    train_idx, val_idx = split_demos(len(demos), val_fraction, seed)
    config = {"lr": float(lr), "decay": float(decay), "batch_size": int(batch_size), "seed": int(seed),
              "val_fraction": float(val_fraction), "obs_dim": demos.obs_dim, "n_actions": n_actions,
              "n_demos": len(demos), "data": demos.fingerprint()}
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(seed))
        policy = BCPolicy(demos.obs_dim, n_actions)
    policy.to(device)
    opt = torch.optim.Adam(policy.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, gamma=decay)
    gen = torch.Generator().manual_seed(int(seed))
    log: list[dict] = []
    start = 0
    run = None
    if out is not None:
        run = RunDir(out, config, resume=resume, overwrite=overwrite, marks=(BC_CHECKPOINT,),
                     what="behaviour-cloning run").prepare()
    ck = run.path / BC_CHECKPOINT if run is not None else None
    if run is not None and run.resuming:
        try:
            saved = torch.load(ck, map_location=device, weights_only=True)
            if saved.get("format") != TRAIN_FORMAT:
                raise InputError(f"format {saved.get('format')!r}")
        except Exception as e:  # noqa: BLE001 - truncated or foreign files raise many types
            raise CheckpointError(f"cannot load {ck} ({load_error(e)}); it may be corrupt: delete it to "
                                  "start over") from e
        run.check_config(saved["config"], where=str(ck), made_with="other data or settings",
                         hint="use another out folder, --overwrite to replace it, or delete it to start over")
        policy.load_state_dict(saved["model"])
        opt.load_state_dict(saved["optimizer"])
        sched.load_state_dict(saved["scheduler"])
        gen.set_state(saved["generator"])
        start, log = int(saved["epoch"]), list(saved["log"])
    bar = tqdm(total=int(epochs), initial=min(start, int(epochs)), desc="behaviour cloning", unit="epoch",
               disable=not progress)
    try:
        for epoch in range(start, int(epochs)):
            t0 = time.monotonic()
            policy.train()
            order = train_idx[torch.randperm(len(train_idx), generator=gen).numpy()]
            tot, correct, steps = 0.0, 0, 0
            lr_now = float(opt.param_groups[0]["lr"])
            for b in range(0, len(order), batch_size):
                obs, act, lens = pad_batch(demos, order[b:b + batch_size])
                logits, _ = policy(obs.to(device), lens)
                loss, c, n = sequence_loss(logits, act.to(device), lens)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                tot, correct, steps = tot + loss.item() * n, correct + c, steps + n
            sched.step()
            val = evaluate_bc(policy, demos, val_idx, batch_size)
            row = {"epoch": epoch + 1, "lr": lr_now, "train_loss": tot / steps, "train_accuracy": correct / steps,
                   "val_loss": val["loss"], "val_accuracy": val["accuracy"], "seconds": time.monotonic() - t0}
            log.append(row)
            bar.update(1)
            bar.set_postfix(loss=f"{row['train_loss']:.3f}",
                            val_acc="-" if val["accuracy"] is None else f"{val['accuracy']:.3f}", refresh=False)
            if ck is not None:
                _save_train_checkpoint(ck, {"format": TRAIN_FORMAT, "config": config, "epoch": epoch + 1,
                                            "log": log, "model": policy.state_dict(), "optimizer": opt.state_dict(),
                                            "scheduler": sched.state_dict(), "generator": gen.get_state()})
    finally:
        bar.close()
    policy.eval()
    return policy, log


# --- saving and loading ---------------------------------------------------------------------
def save_policy(policy: BCPolicy, path, card: dict | None = None) -> Path:
    """Write ``policy`` atomically to ``path`` (fp16 state dict, obs_dim, n_actions and the card;
    ``torch.load(weights_only=True)`` reads it) and its card as JSON beside it (``.json``), through
    :func:`autophoto.cards.ship` (never over a file autophoto did not ship). The card (command,
    config, seed, data, metrics ...) gets the package versions if it lacks them."""
    if not isinstance(policy, BCPolicy):
        raise InputTypeError(f"expected a BCPolicy, got {type(policy).__name__}")
    if card is not None and not isinstance(card, dict):
        raise InputTypeError(f"card must be a dict or None, got {type(card).__name__}")
    card = dict(card or {})
    if "versions" not in card:
        card["versions"] = versions()
    card = _json_clean(card)
    sd = {k: (v.detach().cpu().half() if v.is_floating_point() else v.detach().cpu()).clone().contiguous()
          for k, v in policy.state_dict().items()}

    def write(f, embedded: dict) -> None:  # the card inside the file: the JSON card less its SHA-256
        torch.save({"format": POLICY_FORMAT, "obs_dim": policy.obs_dim, "n_actions": policy.n_actions,
                    "state_dict": sd, "card": embedded}, f)

    return ship_artifact("imitation", write, Path(path), card)


def load_policy(path, map_location="cpu") -> BCPolicy:
    """The :class:`BCPolicy` saved by :func:`save_policy` (float32, eval mode, ``.card`` set)."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"no imitation policy at {path}; make one with "
                               "autophoto.agents.imitation.imitation_recipe(OUT)")
    verify_artifact(path)  # against its card's SHA-256 (shipped policies always have one)
    try:
        ck = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as e:  # noqa: BLE001
        raise InputError(f"{path} is not an autophoto imitation policy or is corrupt ({load_error(e)})") from None
    if not isinstance(ck, dict) or ck.get("format") != POLICY_FORMAT:
        got = ck.get("format") if isinstance(ck, dict) else type(ck).__name__
        raise InputError(f"{path} is not an autophoto imitation policy (format {got!r}, expected {POLICY_FORMAT!r})")
    try:
        policy = BCPolicy(int(ck["obs_dim"]), int(ck["n_actions"]))
        sd = {k: (v.float() if v.is_floating_point() else v) for k, v in ck["state_dict"].items()}
        policy.load_state_dict(sd, strict=True)
    except (KeyError, RuntimeError, TypeError, ValueError, AttributeError) as e:
        raise InputError(f"{path} has weights that do not fit a BCPolicy of obs_dim {ck.get('obs_dim')} and "
                         f"n_actions {ck.get('n_actions')} (wrong shapes or missing tensors): "
                         f"{str(e).splitlines()[0] if str(e) else type(e).__name__}") from e
    policy.card = ck.get("card")
    return policy.to(map_location).eval()


# --- acting ---------------------------------------------------------------------------------
class ImitationAgent(PPOAgent):
    """A :class:`BCPolicy` as a photographer, with PPOAgent's ``run_episode`` and ``run_vec``.
    ``deterministic=False`` (default) samples from the softmax (seeded by ``seed``), True takes
    the argmax; see the module notes. ``scorer_hash`` is the aesthetic model whose features the
    demonstrations were recorded with (default: the policy card's ``data.scorer``), so that
    :func:`~autophoto.agents.common.check_scorer` refuses it on another model's features."""

    def __init__(self, policy: BCPolicy, name: str = "imitation", deterministic: bool = False, seed: int = 0,
                 scorer_hash: str | None = None):
        if not isinstance(policy, BCPolicy):
            raise InputTypeError(f"expected a BCPolicy, got {type(policy).__name__}")
        if scorer_hash is None:
            data = (getattr(policy, "card", None) or {}).get("data")
            scorer_hash = data.get("scorer") if isinstance(data, dict) else None
        self.scorer_hash = None if scorer_hash is None else str(scorer_hash)
        self.policy = policy.eval()
        self.model = policy
        self.name, self.deterministic = name, bool(deterministic)
        self.recurrent = True
        self.device = next(policy.parameters()).device
        self._gen = torch.Generator(device=self.device).manual_seed(int(seed))

    def reseed(self, seed: int) -> None:
        self._gen.manual_seed(int(seed))

    def act(self, obs, state, episode_start):
        """``(actions (N,) int64, state)``; ``state`` is the (h, c) LSTM state (None: zeros)."""
        obs = torch.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device)
        if obs.dim() != 2 or obs.shape[1] != self.policy.obs_dim:
            raise InputError(f"the imitation policy takes observations of {self.policy.obs_dim} features, got "
                             f"shape {tuple(obs.shape)} (another feature mode or aesthetic model?)")
        with torch.inference_mode():
            logits, state = self.policy.step(obs, state, episode_start)
            if self.deterministic:
                a = logits.argmax(-1)
            else:
                a = torch.multinomial(torch.softmax(logits, -1), 1, generator=self._gen)[:, 0]
        return a.cpu().numpy().astype(np.int64), state


# --- the recipe -----------------------------------------------------------------------------
def _stored_config(d: dict) -> dict:
    """A run's stored config read as this version reads it (:meth:`ImitationConfig.from_json`),
    as JSON; one it cannot read is returned as it is (and then differs)."""
    try:
        return ImitationConfig.from_json(d).to_json()
    except (TypeError, ValueError, AttributeError):
        return d


def imitation_recipe(out, preset: str = "cpu", scorer=None, bank_cache=BANK_CACHE, progress: bool = True,
                     command: str | None = None, config: ImitationConfig | None = None, **overrides) -> Path:
    """Generate demonstrations (``out/demos.npz``, resumable), train (``out/bc_checkpoint.pt``,
    resumed when there) and write ``out/imitation.pt`` with its card ``out/imitation.json``.
    The run's configuration: ``config``, or the preset ``preset`` with ``overrides`` (its fields;
    ``env``: an EnvConfig or ``{key: value}`` settings of its env)."""
    if config is not None:
        if overrides:
            raise InputTypeError("give a config or a preset's overrides, not both")
        if not isinstance(config, ImitationConfig):
            raise InputTypeError(f"config must be an ImitationConfig, got {type(config).__name__}")
        cfg = config
    else:
        if preset not in IMITATION_PRESETS:
            raise InputError(f"unknown imitation preset {preset!r}; known presets: {', '.join(IMITATION_PRESETS)}")
        env_changes = overrides.pop("env", None)
        from .config import check_overrides

        check_overrides(ImitationConfig, overrides)
        cfg = replace(IMITATION_PRESETS[preset], **overrides)
        if env_changes:
            cfg = cfg.with_env(env_changes)
    out = Path(out)
    # one run: config.json (less the epochs, which may grow) must agree to go on; the demonstrations
    # and the behaviour cloning check their own files too
    run = RunDir(out, cfg.to_json(), resume=True, marks=("config.json", "demos.npz", BC_CHECKPOINT),
                 what="imitation run")
    stored = run.stored_config()  # an earlier version's flat config read as this version reads it
    run.check_config(_stored_config(stored) if stored is not None else None, ignore=("epochs",),
                     made_with="another imitation config",
                     hint="use the same options, or choose another --out")
    run.prepare()
    run.write_config()
    t0 = time.monotonic()
    demos = generate_demos(None, cfg.n_demos, scorer=scorer, seed=cfg.seed, max_moves=cfg.max_moves,
                           out=out / "demos.npz", progress=progress,
                           env=cfg.env_config(bank_cache=bank_cache, progress=progress))
    t1 = time.monotonic()
    policy, log = train_bc(demos, epochs=cfg.epochs, lr=cfg.lr, decay=cfg.decay, batch_size=cfg.batch_size,
                           seed=cfg.seed, val_fraction=cfg.val_fraction, progress=progress, out=out, resume=True)
    last = log[-1] if log else {}
    attempts = int(demos.attempts.sum())
    card = {
        "command": command or f"imitation_recipe({str(out)!r}, preset={preset!r})",
        "method": "imitation (behaviour cloning of Greedy's successful paths to a local maximum)",
        "config": cfg.to_json(),
        "seed": cfg.seed,
        "data": {"n_demos": len(demos), "n_steps": demos.n_steps, "mean_length": float(demos.lengths.mean()),
                 "attempts": attempts, "kept_rate": len(demos) / max(attempts, 1),
                 "scenes": demos.info["config"]["scenes"], "scorer": demos.info["config"]["scorer"],
                 "fingerprint": demos.fingerprint(), "generation_s": float(demos.info.get("wall_s", t1 - t0))},
        "metrics": {k: last.get(k) for k in ("train_loss", "train_accuracy", "val_loss", "val_accuracy")},
        "epochs": len(log),
        "training_s": time.monotonic() - t1,
    }
    path = save_policy(policy, out / "imitation.pt", card)
    return path


def ship(src, dest, notes: str | None = None, choices_made_on: str | None = None) -> Path:
    """Ship the imitation policy ``src`` (an ``imitation_recipe`` output, its checksum verified) to
    ``dest`` with its card, once its Table II is recorded in it (``autophoto evaluate --methods
    imitation --imitation SRC --record-cards``): a policy is shipped with the numbers it makes.
    ``notes`` and ``choices_made_on`` (the split the recipe was chosen on) are added to the card."""
    src, dest = Path(src), Path(dest)
    if src.resolve() == dest.resolve():
        raise InputError(f"{src} is already at {dest}: ship a run's imitation.pt into another path")
    policy = load_policy(src)
    recorded = read_card(src, required=False)  # the JSON card holds what evaluate recorded
    card = {**(policy.card or {}), **(recorded.to_json() if recorded is not None else {})}
    t2 = (card.get("metrics") or {}).get("table2")
    if not t2 or "imitation" not in t2:
        raise InputError(f"{src}'s card has no Table II: record it first with autophoto evaluate --methods imitation "
                         f"--imitation {src} --record-cards (and the same --env.* options it was trained with)")
    card.pop("sha256", None)
    if notes is not None:
        card["notes"] = str(notes)
    if choices_made_on is not None:
        card["choices_made_on"] = str(choices_made_on)
    return save_policy(policy, dest, card)


__all__ = ["Demos", "generate_demos", "BCPolicy", "sequence_loss", "pad_batch", "evaluate_bc", "split_demos",
           "train_bc", "save_policy", "load_policy", "ImitationAgent", "ImitationConfig", "IMITATION_PRESETS",
           "imitation_recipe", "ship"]
