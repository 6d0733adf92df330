"""The agent's network and its files: tensors plus JSON, never pickled code.

An SB3 zip stores its ``data`` entries (spaces, schedules, policy class) with cloudpickle, so
opening one can run whatever the file's author put there. AutoPhoto's own agent files hold only
what ``torch.load(..., weights_only=True)`` reads: the policy's ``state_dict`` and a
:class:`PolicySpec` of plain values, from which the policy is rebuilt. Two formats:

* **agent** (:data:`AGENT_FORMAT`, e.g. the shipped ``weights/agent-cpu.pt``): spec, fp16 weights,
  the aesthetic model's hash. Written by :func:`save_agent_file` (``ppo.ship``).
* **training checkpoint** (:data:`CHECKPOINT_FORMAT`, ``checkpoints/latest.pt``, ``final.pt``): spec,
  fp32 weights, the optimiser's state, step counters and the torch / numpy RNG states, everything
  ``ppo.train(resume=True)`` restores. Written by :func:`save_checkpoint`.

A foreign SB3 zip is read only through its ``policy.pth`` member (:func:`read_sb3_policy`), never
through its pickled members; :func:`export_sb3` writes an SB3 zip for ``RecurrentPPO.load``.
"""

from __future__ import annotations

import io
import zipfile
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from .._io import MAX_JSON_GZ_BYTES, atomic_write, temp_name
from ..cards import verify_artifact
from ..constants import N_ACTIONS, N_ACTIONS_REDUCED, POLICY_HEAD, POLICY_LSTM, POLICY_PRE_LSTM, POLICY_TRUNK
from ..errors import CheckpointError, load_error  # noqa: F401 - re-exported

AGENT_FORMAT = "autophoto-agent/1"
CHECKPOINT_FORMAT = "autophoto-ppo-checkpoint/1"
#: upper bound on the observation width a policy file may declare (the paper's 960 features x 4)
MAX_OBS_DIM = 4096
#: the most a member of an SB3 zip may inflate to (its header's size is checked before anything is
#: inflated; a shipped agent's policy.pth is ~4 MB): the cap of the gzipped results files
MAX_ZIP_MEMBER_BYTES = MAX_JSON_GZ_BYTES


# -- the network ---------------------------------------------------------------------------------
class PreLSTM(BaseFeaturesExtractor):
    """The authors' FC 512 + tanh between the aesthetic features and the LSTM."""

    def __init__(self, observation_space, features_dim: int = POLICY_PRE_LSTM):
        super().__init__(observation_space, features_dim)
        self.net = nn.Sequential(nn.Linear(int(np.prod(observation_space.shape)), features_dim), nn.Tanh())

    def forward(self, obs):
        return self.net(obs)


def policy_kwargs(lstm: bool = True) -> dict:
    arch = [*POLICY_TRUNK, POLICY_HEAD]
    kw = dict(features_extractor_class=PreLSTM, features_extractor_kwargs=dict(features_dim=POLICY_PRE_LSTM),
              net_arch=dict(pi=list(arch), vf=list(arch)), activation_fn=nn.Tanh)
    if lstm:
        kw.update(lstm_hidden_size=POLICY_LSTM, n_lstm_layers=1, shared_lstm=True, enable_critic_lstm=False)
    else:
        # "w/o LSTM" ablation: the LSTM's place is taken by an FC of the same width
        kw["net_arch"] = dict(pi=[POLICY_LSTM, *arch], vf=[POLICY_LSTM, *arch])
    return kw


@dataclass(frozen=True)
class PolicySpec:
    """What rebuilds a policy: observation width, number of actions, recurrent or not."""

    obs_dim: int
    n_actions: int = N_ACTIONS
    lstm: bool = True

    def __post_init__(self):
        for k, kind in (("obs_dim", int), ("n_actions", int), ("lstm", bool)):
            v = getattr(self, k)
            if type(v) is not kind:
                raise CheckpointError(f"policy spec: {k} must be {kind.__name__}, got {v!r}")
        if not 1 <= self.obs_dim <= MAX_OBS_DIM:
            raise CheckpointError(f"policy spec: obs_dim must be in 1..{MAX_OBS_DIM}, got {self.obs_dim}")
        if self.n_actions not in (N_ACTIONS, N_ACTIONS_REDUCED):
            raise CheckpointError(f"policy spec: n_actions must be {N_ACTIONS} or {N_ACTIONS_REDUCED}, "
                                  f"got {self.n_actions}")

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, d) -> PolicySpec:
        if not isinstance(d, dict) or set(d) != set(cls.__dataclass_fields__):
            raise CheckpointError(f"policy spec must be a dict with keys {sorted(cls.__dataclass_fields__)}, "
                                  f"got {d!r}"[:300])
        return cls(**d)

    def spaces(self):
        import gymnasium as gym

        return (gym.spaces.Box(-np.inf, np.inf, shape=(self.obs_dim,), dtype=np.float32),
                gym.spaces.Discrete(self.n_actions))


def policy_class(lstm: bool):
    if lstm:
        from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy

        return RecurrentActorCriticPolicy
    from stable_baselines3.common.policies import ActorCriticPolicy

    return ActorCriticPolicy


def build_policy(spec: PolicySpec):
    """A fresh SB3 policy of ``spec`` (random weights, eval mode, CPU)."""
    obs_space, act_space = spec.spaces()
    pol = policy_class(spec.lstm)(obs_space, act_space, lr_schedule=lambda _: 0.0, **policy_kwargs(spec.lstm))
    return pol.eval()


def spec_of(policy) -> PolicySpec:
    return PolicySpec(obs_dim=int(policy.observation_space.shape[0]), n_actions=int(policy.action_space.n),
                      lstm=hasattr(policy, "lstm_actor"))


def spec_from_state_dict(sd: dict, where) -> PolicySpec:
    """Infer the spec of an AutoPhoto policy from its weights (an SB3 zip's ``policy.pth``)."""
    try:
        w = sd["features_extractor.net.0.weight"]
        spec = PolicySpec(obs_dim=int(w.shape[1]), n_actions=int(sd["action_net.weight"].shape[0]),
                          lstm="lstm_actor.weight_ih_l0" in sd)
    except (KeyError, AttributeError, IndexError, TypeError) as e:
        raise CheckpointError(
            f"{where}: its weights are not those of an AutoPhoto policy (missing {e}). autophoto reads only the "
            "policy.pth tensors of an SB3 zip, never its pickled members; a policy of another architecture needs "
            "RecurrentPPO.load (which unpickles: only for files you trust) and PPOAgent(model)") from None
    return spec


def policy_from_state_dict(spec: PolicySpec, sd: dict, where):
    """Rebuild the policy of ``spec`` and load ``sd`` (fp16 tensors are cast to fp32)."""
    pol = build_policy(spec)
    if not isinstance(sd, dict) or not all(isinstance(v, torch.Tensor) for v in sd.values()):
        raise CheckpointError(f"{where}: state_dict must be a dict of tensors")
    sd = {k: (v.float() if v.is_floating_point() else v) for k, v in sd.items()}
    try:
        pol.load_state_dict(sd, strict=True)
    except RuntimeError as e:
        raise CheckpointError(f"{where}: its weights do not fit an AutoPhoto policy of {spec} "
                              f"({str(e).splitlines()[0]})") from None
    return pol.eval()


# -- files ---------------------------------------------------------------------------------------
def _torch_read(path, data: bytes | None = None) -> object:
    try:
        return torch.load(io.BytesIO(data) if data is not None else path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - truncated zip, random bytes, pickled code ...
        raise CheckpointError(f"cannot load {path} ({load_error(e)}); it may be corrupt, or not a "
                              "tensors-only file (autophoto never unpickles code)") from None


def _zip_member(z: zipfile.ZipFile, name: str, path) -> bytes:
    """Member ``name`` of zip ``z``, refused (naming the file) when its header says it inflates past
    :data:`MAX_ZIP_MEMBER_BYTES`, before anything is inflated; read in 1 MiB pieces, so a header
    that lies cannot make one read inflate more."""
    cap = MAX_ZIP_MEMBER_BYTES
    why = f"past the {cap >> 20} MiB an agent's {name} may take: not an AutoPhoto policy (nothing was inflated)"
    size = z.getinfo(name).file_size
    if size > cap:
        raise CheckpointError(f"{path}: its {name} inflates to {size / 2**20:,.0f} MiB, {why}")
    parts, total = [], 0
    with z.open(name) as f:
        while piece := f.read(1 << 20):
            total += len(piece)
            if total > cap:
                raise CheckpointError(f"{path}: its {name} inflates {why}")
            parts.append(piece)
    return b"".join(parts)


def _save_torch(path, payload: dict) -> Path:
    return atomic_write(path, lambda f: torch.save(payload, f))


def agent_file_payload(policy, scorer_hash: str | None = None, fp16: bool = True) -> dict:
    """What an agent file (:data:`AGENT_FORMAT`) of ``policy`` holds: its spec, the aesthetic
    model's hash and its weights (fp16 with ``fp16``); ``torch.save`` it."""
    sd = {k: (v.detach().cpu().half() if fp16 and v.is_floating_point() else v.detach().cpu()).clone()
          for k, v in policy.state_dict().items()}
    return {"format": AGENT_FORMAT, "spec": spec_of(policy).to_json(),
            "scorer_hash": None if scorer_hash is None else str(scorer_hash), "state_dict": sd}


def save_agent_file(policy, path, scorer_hash: str | None = None, fp16: bool = True) -> Path:
    """Write ``policy`` as an agent file (:data:`AGENT_FORMAT`), atomically."""
    return _save_torch(path, agent_file_payload(policy, scorer_hash, fp16))


def _np_rng_state() -> dict:
    name, keys, pos, has_gauss, gauss = np.random.get_state()
    return {"name": str(name), "keys": torch.from_numpy(np.asarray(keys, dtype=np.int64)), "pos": int(pos),
            "has_gauss": int(has_gauss), "gauss": float(gauss)}


def _set_np_rng_state(d: dict) -> None:
    np.random.set_state((d["name"], d["keys"].numpy().astype(np.uint32), d["pos"], d["has_gauss"], d["gauss"]))


def save_checkpoint(model, path, state: dict) -> Path:
    """A training checkpoint of an SB3 ``model``: weights, optimiser, counters, RNG states and
    the run's ``state`` (a JSON-able dict: steps, zeta, wall time, ``scorer_hash`` ...)."""
    import json

    counters = {"num_timesteps": int(model.num_timesteps), "n_updates": int(model._n_updates),  # noqa: SLF001 - SB3's update counter (no public API)
                "state_json": json.dumps(state, default=str)}
    h = state.get("scorer_hash")
    return _save_torch(path, {"format": CHECKPOINT_FORMAT, "spec": spec_of(model.policy).to_json(),
                              "scorer_hash": None if h is None else str(h),
                              "state_dict": model.policy.state_dict(), "optimizer": model.policy.optimizer.state_dict(),
                              "counters": counters, "rng": {"torch": torch.get_rng_state(), "numpy": _np_rng_state()}})


def read_checkpoint(path, hint: str | None = None) -> dict:
    """The payload of a training checkpoint (validated); ``hint``: what the error of a file that is
    not one tells the reader to do (default: that of a run's own checkpoint)."""
    ck = _torch_read(path)
    if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
        got = ck.get("format") if isinstance(ck, dict) else type(ck).__name__
        what = ("an agent file: the policy alone, without the optimiser state training continues from"
                if got == AGENT_FORMAT else f"format {got!r}")
        raise CheckpointError(f"{path} is not an autophoto training checkpoint ({what}); "
                              f"{hint or 'it may be corrupt: delete it to restart from a milestone copy or from scratch'}")
    return ck


def restore_checkpoint(model, ck: dict, where) -> None:
    """Load a :func:`read_checkpoint` payload into a freshly made SB3 ``model``."""
    spec = PolicySpec.from_json(ck.get("spec"))
    if spec != spec_of(model.policy):
        raise CheckpointError(f"{where} holds a policy of {spec}, not the configured {spec_of(model.policy)}")
    try:
        model.policy.load_state_dict(ck["state_dict"], strict=True)
        model.policy.optimizer.load_state_dict(ck["optimizer"])
        model.num_timesteps = int(ck["counters"]["num_timesteps"])
        model._n_updates = int(ck["counters"]["n_updates"])  # noqa: SLF001 - SB3's update counter, restored
        torch.set_rng_state(ck["rng"]["torch"])
        _set_np_rng_state(ck["rng"]["numpy"])
    except (KeyError, RuntimeError, TypeError, ValueError) as e:
        raise CheckpointError(f"{where} is incomplete or corrupt ({type(e).__name__}: {str(e)[:200]}); delete it to "
                              "restart from a milestone copy or from scratch") from None


def read_sb3_members(path) -> tuple[dict, dict | None]:
    """``(policy state_dict, optimizer state_dict or None)`` of an SB3 zip, read from its
    ``policy.pth`` / ``policy.optimizer.pth`` members with ``weights_only=True`` only."""
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            if "policy.pth" not in names:
                raise CheckpointError(f"{path}: an SB3 zip without policy.pth; autophoto reads only that member "
                                      "(never the pickled ones)")
            sd = _torch_read(f"{path}:policy.pth", _zip_member(z, "policy.pth", path))
            opt = (_torch_read(f"{path}:policy.optimizer.pth", _zip_member(z, "policy.optimizer.pth", path))
                   if "policy.optimizer.pth" in names else None)
    except (zipfile.BadZipFile, OSError, EOFError, zlib.error) as e:
        raise CheckpointError(f"cannot load {path} ({type(e).__name__}: {e}); the file may be corrupt") from None
    if not isinstance(sd, dict):
        raise CheckpointError(f"{path}: policy.pth is not a state_dict")
    return sd, opt


def read_sb3_policy(path):
    """The AutoPhoto policy inside an SB3 zip, rebuilt from ``policy.pth`` alone."""
    sd, _ = read_sb3_members(path)
    return policy_from_state_dict(spec_from_state_dict(sd, path), sd, path)


def read_agent_file(path) -> tuple[object, str | None]:
    """``(policy, scorer_hash)`` of an agent file, a training checkpoint or an SB3 zip (through
    ``policy.pth`` only), after checking it against its card's SHA-256 when it has one."""
    path = Path(path)
    verify_artifact(path)
    if _is_sb3_zip(path):
        return read_sb3_policy(path), None
    ck = _torch_read(path)
    if not isinstance(ck, dict) or ck.get("format") not in (AGENT_FORMAT, CHECKPOINT_FORMAT):
        got = ck.get("format") if isinstance(ck, dict) else type(ck).__name__
        raise CheckpointError(f"{path} is not an autophoto agent (format {got!r}, expected {AGENT_FORMAT!r}); "
                              "it may be corrupt")
    spec = PolicySpec.from_json(ck.get("spec"))
    h = ck.get("scorer_hash")
    return policy_from_state_dict(spec, ck.get("state_dict"), path), (None if h is None else str(h))


def _is_sb3_zip(path) -> bool:
    # torch.save files are zips too (members under one folder); SB3's have these at the top
    try:
        with zipfile.ZipFile(path) as z:
            return bool({"policy.pth", "data", "_stable_baselines3_version"} & set(z.namelist()))
    except (zipfile.BadZipFile, OSError):
        return False


def export_sb3(policy, path, lstm: bool | None = None) -> Path:
    """Write ``policy`` as an SB3 zip (fp32) that ``RecurrentPPO.load`` (``PPO.load`` for an MLP
    policy) opens; the algorithm's other settings are SB3's defaults."""
    import gymnasium as gym
    from sb3_contrib import RecurrentPPO
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    spec = spec_of(policy)
    obs_space, act_space = spec.spaces()

    class _Spaces(gym.Env):  # only the spaces: SB3 needs an env to build an algorithm
        observation_space, action_space = obs_space, act_space

        def reset(self, *, seed=None, options=None):
            return np.zeros(obs_space.shape, np.float32), {}

        def step(self, action):
            return np.zeros(obs_space.shape, np.float32), 0.0, True, False, {}

    algo = (RecurrentPPO, "MlpLstmPolicy") if spec.lstm else (PPO, "MlpPolicy")
    model = algo[0](algo[1], DummyVecEnv([_Spaces]), policy_kwargs=policy_kwargs(spec.lstm), device="cpu",
                    n_steps=64, batch_size=64)
    model.policy.load_state_dict({k: v.float() for k, v in policy.state_dict().items()})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(temp_name("tmp", path.name))  # a killed export's leftover is marked
    try:
        model.save(tmp)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
