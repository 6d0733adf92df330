"""The AutoPhoto agent: RecurrentPPO (sb3-contrib) on the batched photographer environment.

The authors' network (REFERENCE.md "Policy and training")::

    features (960) -> FC 512 -> LSTM 256 -> FC 256 -> FC 256 -> { policy FC 128 -> 9 logits
                                                                  value  FC 128 -> 1 }     (tanh)

(960 features from the paper's width-64 aesthetic model; 480 from the cpu preset's width 32.)

What sb3-contrib 2.9 allows, and what we chose:

* FC 512 before the LSTM is a features extractor (:class:`PreLSTM`), tanh.
* One LSTM of 256 for actor and critic (``shared_lstm=True, enable_critic_lstm=False``), as the
  authors. sb3-contrib stops the value loss's gradient at the shared LSTM (it detaches the
  critic's copy of the LSTM output), so only the policy loss trains the LSTM and the FC 512.
* SB3 2.x has no shared MLP layers after the recurrent core: the two FC 256 layers are
  duplicated per head (``net_arch = dict(pi=[256, 256, 128], vf=[256, 256, 128])``).
* PPO hyper-parameters are the library defaults of the authors' time (constants.PPO_*):
  gamma 0.99, n_steps 128, lr 2.5e-4, entropy 0.01, GAE 0.95, 4 epochs, clip 0.2, value 0.5,
  grad norm 0.5, 8 minibatches (= envs), i.e. minibatches of 128 steps.

Presets: ``paper`` (1.5 M steps; for a GPU) and ``cpu`` (the budget that fits <= 90 minutes of
our 2-core machine, measured; see :data:`PRESETS`). Training checkpoints atomically at the
paper's milestones and every few minutes, as tensors plus JSON (:mod:`.network`: nothing that
is loaded is ever unpickled), and resumes (``resume=True``): weights, optimiser, step and
update counts, RNG states, the exploration counter zeta and the learning-rate schedule continue; the
environments restart their episodes (SB3 resets the env at the start of ``learn``), so a
resumed run is statistically, not bitwise, the same as an uninterrupted one.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from ..cards import record_metrics  # noqa: F401 - re-exported (autophoto.cards holds it)
from ..errors import InputError, MissingFileError
from ..paths import BANK_CACHE, SHIPPED_AGENT, WEIGHTS_DIR, shipped  # noqa: F401 - re-exported
from ..runs import RunDir, write_json
from ..versions import versions
from . import network
from .config import (  # noqa: F401 - re-exported
    CPU,
    PAPER,
    PAPER_CPU,
    PRESETS,
    AgentConfig,
    apply_env,
    check_overrides,
    preset,
)
from .network import CheckpointError, PreLSTM, policy_kwargs  # noqa: F401 - re-exported


# -- environments and models -------------------------------------------------------------------
def make_env(cfg: AgentConfig, scorer=None, bank_cache=BANK_CACHE, mode: str = "train", progress: bool = False,
             placement=None, **kw):
    """The batched vector env of a config (wrapped in SB3's VecMonitor for episode stats): in this
    process, or split over ``cfg.env_workers`` env workers placed by ``placement`` (an
    :class:`autophoto.env.workers.Placement`; a Ray placement uses workers even for one)."""
    from stable_baselines3.common.vec_env import VecMonitor

    from ..env.vector import BatchedAutoPhotoVecEnv

    env_cfg = cfg.env_config(mode=mode, bank_cache=bank_cache, progress=progress)
    if cfg.env_workers > 1 or getattr(placement, "ray", None) is not None:
        from ..env.workers import WorkerVecEnv

        vec = WorkerVecEnv(cfg.n_envs, cfg.env_workers, config=env_cfg, scorer=scorer, placement=placement, **kw)
    else:
        vec = BatchedAutoPhotoVecEnv(cfg.n_envs, scorer=scorer, config=env_cfg, **kw)
    vec.seed(cfg.seed)
    return VecMonitor(vec, info_keywords=("success", "steps", "collisions"))


def make_model(cfg: AgentConfig, env, device: str = "auto", tensorboard_log=None):
    from sb3_contrib import RecurrentPPO
    from stable_baselines3 import PPO

    common = dict(learning_rate=cfg.learning_rate, n_steps=cfg.n_steps, batch_size=cfg.batch_size,
                  n_epochs=cfg.n_epochs, gamma=cfg.gamma, gae_lambda=cfg.gae_lambda, clip_range=cfg.clip_range,
                  ent_coef=cfg.ent_coef, vf_coef=cfg.vf_coef, max_grad_norm=cfg.max_grad_norm,
                  policy_kwargs=policy_kwargs(cfg.lstm), seed=cfg.seed, device=device, verbose=0,
                  tensorboard_log=tensorboard_log)
    if cfg.lstm:
        return RecurrentPPO("MlpLstmPolicy", env, **common)
    return PPO("MlpPolicy", env, **common)


# -- checkpoints --------------------------------------------------------------------------------
# What makes a folder a training run (the checkpoint it resumes from), and what --overwrite deletes.
RUN_MARKS = ("checkpoints/latest.pt", "checkpoints/latest.zip")
RUN_FILES = RUN_MARKS + ("checkpoints", "final.pt", "config.json", "versions.json", "progress.csv",
                         "progress.part*.csv", "tb")


def open_run(cfg: AgentConfig, out, resume: bool = False, overwrite: bool = False) -> RunDir:
    """The run folder ``out`` of ``cfg`` (:class:`autophoto.runs.RunDir`): a run there (a
    checkpoint) needs ``resume`` or ``overwrite``."""
    return RunDir(out, cfg.to_json(), resume=resume, overwrite=overwrite, marks=RUN_MARKS, owned=RUN_FILES,
                  what="run")


class TrainCallback(BaseCallback):
    """Progress bar, success-rate logging, milestone and periodic atomic checkpoints
    (taken at rollout starts, i.e. right after a PPO update)."""

    def __init__(self, out: Path, cfg: AgentConfig, zeta, state: dict, progress: bool = True):
        super().__init__()
        self.out, self.cfg, self.zeta, self.state, self.progress = out, cfg, zeta, state, progress
        self.last_save = time.monotonic()
        self.t0 = time.monotonic()
        self.pbar = None
        self.recent: list[dict] = []

    def _on_training_start(self) -> None:
        from .._progress import tqdm

        # SB3's learn() starts with a seeded env.reset(), which restarts zeta: restore it
        self.zeta.value = int(self.state["zeta"])
        self.pbar = tqdm(total=self.cfg.total_steps, initial=self.model.num_timesteps, desc="PPO-LSTM",
                         unit="step", disable=not self.progress, smoothing=0.05)

    def _on_step(self) -> bool:
        if self.pbar is not None:
            self.pbar.update(self.model.num_timesteps - self.pbar.n)
        for done, info in zip(self.locals["dones"], self.locals["infos"]):
            if done and "success" in info:
                self.recent.append(info)
        return True

    def _on_rollout_end(self) -> None:
        if self.recent:
            eps = self.recent[-200:]
            self.logger.record("autophoto/success_rate", float(np.mean([e["success"] for e in eps])))
            self.logger.record("autophoto/ep_steps", float(np.mean([e["steps"] for e in eps])))
            self.logger.record("autophoto/better_than_init", float(np.mean([e["better_than_init"] for e in eps])))
            self.logger.record("autophoto/zeta", int(self.zeta.value))
            self.logger.record("time/wall_minutes", (self.state["wall_s"] + time.monotonic() - self.t0) / 60)
            self.recent = self.recent[-200:]

    def _on_rollout_start(self) -> None:
        n = self.model.num_timesteps
        due = [m for m in self.cfg.milestones if m <= n and m not in self.state["milestones_saved"]]
        periodic = time.monotonic() - self.last_save >= 60 * self.cfg.checkpoint_minutes
        if due or periodic:
            self.save(milestones=due)

    def save(self, milestones=()) -> None:
        """Checkpoint atomically: ``latest.pt`` holds the weights, the optimiser, the RNG states
        and the run's state (steps, zeta, wall time, milestones), so it is complete by itself;
        ``state.json`` mirrors the state for people and is written after it."""
        n = self.model.num_timesteps
        self.state.update(num_timesteps=int(n), zeta=int(self.zeta.value),
                          wall_s=self.state["wall_s"] + time.monotonic() - self.t0)
        self.state["milestones_saved"] = sorted({*self.state["milestones_saved"], *map(int, milestones)})
        self.t0 = time.monotonic()
        ck = self.out / "checkpoints"
        network.save_checkpoint(self.model, ck / "latest.pt", self.state)
        for m in milestones:
            keep(ck / "latest.pt", ck / f"step_{m}.pt")
        write_json(ck / "state.json", self.state)
        self.last_save = time.monotonic()

    def _on_training_end(self) -> None:
        if self.pbar is not None:
            self.pbar.close()



def keep(src: Path, dest: Path) -> bool:
    """Copy a checkpoint to ``dest`` atomically, unless ``dest`` exists: a milestone, once written,
    is never overwritten (a resumed or continued run keeps the first copy). True if written."""
    from .._io import atomic_write

    if dest.exists():
        return False
    atomic_write(dest, lambda f: f.write(src.read_bytes()))
    return True


def _saved_state(ck: Path) -> tuple[dict, dict | None]:
    """``(state, checkpoint payload)`` of a run's checkpoint folder. ``latest.pt`` is the
    authority (it carries its own state); a run saved as ``latest.zip`` (the SB3-zip checkpoints of older runs) is
    read through its ``policy.pth`` / ``policy.optimizer.pth`` tensors and ``state.json``."""
    if (ck / "latest.pt").exists():
        payload = network.read_checkpoint(ck / "latest.pt")
        try:
            return json.loads(payload["counters"]["state_json"]), payload
        except (KeyError, TypeError, json.JSONDecodeError) as e:
            raise CheckpointError(f"{ck / 'latest.pt'} holds no run state ({e}); delete it to restart from a "
                                  "milestone copy or from scratch") from None
    try:
        return json.loads((ck / "state.json").read_text()), None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise CheckpointError(f"{ck / 'state.json'} is missing or corrupt ({e}); delete {ck} to start over") from e


def read_init(cfg: AgentConfig) -> dict:
    """The checkpoint payload a fine-tune (``cfg.init_from``) starts from, checked against the
    config's policy (recurrent or not, number of actions) before any environment is built."""
    path = Path(cfg.init_from)
    what = "a training checkpoint of another run (its checkpoints/latest.pt, a checkpoints/step_N.pt or its final.pt)"
    if path.is_dir():
        found = [p for p in (path / "checkpoints" / "latest.pt", path / "final.pt") if p.is_file()]
        raise CheckpointError(f"--init-from {path} is a folder, give the checkpoint file: {what}"
                              f"{f', e.g. {found[0]}' if found else ''}")
    if not path.is_file():
        raise CheckpointError(f"--init-from {path}: no such file; give {what}")
    try:
        payload = network.read_checkpoint(path, hint=f"a fine-tune starts from {what}")
    except CheckpointError as e:
        hint = "" if "a fine-tune starts from" in str(e) else f"; a fine-tune starts from {what}"
        raise CheckpointError(f"--init-from: {e}{hint}") from None
    spec = network.PolicySpec.from_json(payload.get("spec"))
    if spec.lstm != cfg.lstm or spec.n_actions != cfg.env.n_actions:
        raise CheckpointError(f"--init-from {path} holds a policy of {spec}, but this run trains one with "
                              f"lstm={cfg.lstm}, n_actions={cfg.env.n_actions}; fine-tune with the flags it was "
                              "trained with (--no-lstm, --n-actions)")
    return payload


def _start_from(model, payload: dict, path, scorer_hash: str) -> dict:
    """Load a fine-tune's start (weights, optimiser) into ``model``; the steps of this run count
    from 0. Returns what the run records of it (the file, its SHA-256, its steps and zeta)."""
    from .._io import sha256_file

    spec = network.PolicySpec.from_json(payload.get("spec"))
    if spec != network.spec_of(model.policy):
        raise CheckpointError(f"--init-from {path} holds a policy of {spec}, not the configured "
                              f"{network.spec_of(model.policy)} (another --features?)")
    if payload.get("scorer_hash") not in (None, scorer_hash):
        raise CheckpointError(f"--init-from {path} was trained on the features of aesthetic model "
                              f"{payload['scorer_hash']}, not of the one loaded now ({scorer_hash}); give its "
                              "--weights")
    try:
        src = json.loads(payload["counters"]["state_json"])
        model.policy.load_state_dict(payload["state_dict"], strict=True)
        model.policy.optimizer.load_state_dict(payload["optimizer"])
    except (KeyError, RuntimeError, TypeError, ValueError, json.JSONDecodeError) as e:
        raise CheckpointError(f"--init-from {path} is incomplete or corrupt ({type(e).__name__}: "
                              f"{str(e)[:200]})") from None
    return {"path": str(path), "sha256": sha256_file(path),
            "num_timesteps": int(src.get("num_timesteps", payload["counters"]["num_timesteps"])),
            "zeta": int(src.get("zeta", 0)), "wall_s": float(src.get("wall_s", 0.0))}


def _restore(model, ck: Path, payload: dict | None, state: dict) -> None:
    if payload is not None:
        network.restore_checkpoint(model, payload, ck / "latest.pt")
        return
    sd, opt = network.read_sb3_members(ck / "latest.zip")  # an older run (SB3-zip checkpoint)
    try:
        model.policy.load_state_dict(sd, strict=True)
        if opt is not None:
            model.policy.optimizer.load_state_dict(opt)
    except (RuntimeError, ValueError, KeyError) as e:
        raise CheckpointError(f"{ck / 'latest.zip'} does not fit the configured policy ({e}); it may be "
                              "corrupt") from None
    model.num_timesteps = int(state["num_timesteps"])


def train(cfg: AgentConfig, out, resume: bool = False, scorer=None, bank_cache=BANK_CACHE, device: str = "auto",
          progress: bool = True, overwrite: bool = False, placement=None):
    """Train (or resume) a run into ``out``: ``checkpoints/latest.pt`` (+ milestone copies
    ``step_N.pt`` and ``state.json``), ``progress.csv`` (SB3 logger), ``final.pt``,
    ``config.json`` and ``versions.json``. Checkpoints are tensors plus JSON
    (:mod:`autophoto.agents.network`); a resumed run restores weights, optimiser, counters and
    RNG states, and restarts the environments' episodes (statistically, not bitwise, the
    uninterrupted run). A folder that holds a run needs ``resume`` (the same config, but for
    ``total_steps`` and ``env_workers``) or ``overwrite`` (deletes it first); see :func:`open_run`.
    ``placement``: where ``cfg.env_workers`` env workers run (:class:`autophoto.env.workers.Placement`:
    processes here, or Ray actors); not part of the run's config, so a run may resume elsewhere."""
    import torch
    from stable_baselines3.common.logger import configure

    out = Path(out)
    ck = out / "checkpoints"
    init = read_init(cfg) if cfg.init_from is not None else None  # checked before any long work
    if placement is not None:
        placement.check()  # e.g. --ray without Ray installed
    run = open_run(cfg, out, resume, overwrite)
    state = {"num_timesteps": 0, "zeta": 0, "wall_s": 0.0, "milestones_saved": [], "config": cfg.to_json()}
    payload = None
    if run.resuming:
        saved, payload = _saved_state(ck)
        try:  # the stored config read as this version reads it (fields added since take their defaults)
            stored = AgentConfig.from_json(saved["config"]).to_json()
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise CheckpointError(f"the run state in {ck} is corrupt ({e}); delete {ck} to start over") from None
        run.check_config(stored, ignore=("total_steps", "env_workers"), where=f"the checkpoint in {ck}", made_with="another config",
                         hint="use another --out, --overwrite to replace it, or delete it to start over")
        state.update(saved, config=cfg.to_json())
    run.prepare(reclaim=("checkpoints",))  # temporary files of a killed run; the old run, for overwrite
    run.write_config()

    env = make_env(cfg, scorer=scorer, bank_cache=bank_cache, progress=progress, placement=placement)
    scorer_hash = str(env.venv.scorer.hash)
    if state.get("scorer_hash") not in (None, scorer_hash):
        env.close()
        raise CheckpointError(f"the run in {out} was trained on the features of aesthetic model "
                              f"{state['scorer_hash']}, not of the one loaded now ({scorer_hash}); resume with that "
                              "model, or train a new run in another --out")
    state["scorer_hash"] = scorer_hash
    zeta = env.venv.zeta
    tb = None
    try:
        import tensorboard  # noqa: F401

        tb = str(out / "tb")
    except ImportError:
        pass
    model = make_model(cfg, env, device=device)
    if state["num_timesteps"] > 0:
        _restore(model, ck, payload, state)  # weights, optimiser, counters and (latest.pt) RNG states
        env.venv.seed(cfg.seed + int(state["num_timesteps"]))  # new episodes, not a replay of the first
    elif init is not None:
        try:
            state["init_from"] = _start_from(model, init, cfg.init_from, scorer_hash)
        except CheckpointError:
            env.close()
            raise
        state["zeta"] = state["init_from"]["zeta"]
    if payload is None:  # a fresh run (or one saved without RNG states)
        torch.manual_seed(cfg.seed + state["num_timesteps"])
    if (out / "progress.csv").exists():
        # SB3's CSV logger truncates its file: keep the earlier part(s) of the learning curve
        k = 1 + len(list(out.glob("progress.part*.csv")))
        os.replace(out / "progress.csv", out / f"progress.part{k}.csv")
    fmt = ["csv"] + (["tensorboard"] if tb else [])
    model.set_logger(configure(str(out), fmt))
    cb = TrainCallback(out, cfg, zeta, state, progress=progress)
    remaining = cfg.total_steps - model.num_timesteps
    if remaining > 0:
        try:
            model.learn(remaining, callback=cb, reset_num_timesteps=False, log_interval=1)
        except KeyboardInterrupt:
            cb.save()
            env.close()
            raise
        except BaseException:
            env.close()  # env workers (processes, Ray actors) end with the run
            raise
        cb.save(milestones=[m for m in cfg.milestones if m <= model.num_timesteps
                            and m not in state["milestones_saved"]])
    _keep_final(out, model.num_timesteps)
    network.save_checkpoint(model, out / "final.pt", state)
    env.close()
    return model, state


def _keep_final(out: Path, steps: int) -> None:
    """A run continued past its end (resumed with more steps) writes a new ``final.pt``: the old
    one is kept first as ``checkpoints/step_N.pt`` (N its steps), so no checkpoint is lost."""
    final = out / "final.pt"
    if not final.is_file():
        return
    n = int(json.loads(network.read_checkpoint(final)["counters"]["state_json"])["num_timesteps"])
    if n != steps:
        keep(final, out / "checkpoints" / f"step_{n}.pt")



# -- logs ---------------------------------------------------------------------------------------
CURVE_KEYS = {"time/total_timesteps": "steps", "autophoto/success_rate": "success_rate",
              "rollout/ep_rew_mean": "ep_reward", "rollout/ep_len_mean": "ep_length",
              "autophoto/better_than_init": "better_than_init", "time/wall_minutes": "wall_minutes",
              "train/entropy_loss": "entropy_loss", "train/value_loss": "value_loss",
              "train/approx_kl": "approx_kl", "train/clip_fraction": "clip_fraction",
              "train/policy_gradient_loss": "policy_loss", "train/explained_variance": "explained_variance"}


def read_progress(path) -> list[dict]:
    """The learning curve of a run from SB3's ``progress.csv`` (and the ``progress.partK.csv`` of
    earlier parts of a resumed run): one dict per PPO iteration with ``steps``,
    ``success_rate``, ``ep_reward``, ``ep_length``, ... (missing values left out), by steps."""
    import csv

    path = Path(path)
    if path.is_dir():
        parts = sorted(path.glob("progress.part*.csv"), key=lambda p: int(p.stem[len("progress.part"):]))
        path = path / "progress.csv"
        files = [*parts, path] if path.exists() else parts
    else:
        files = [path] if path.exists() else []
    if not files:
        raise MissingFileError(f"no training log at {path}")
    rows = []
    for f in files:
        with open(f, newline="") as fh:
            for rec in csv.DictReader(fh):
                row = {short: float(rec[k]) for k, short in CURVE_KEYS.items() if rec.get(k) not in (None, "")}
                if "steps" in row:
                    rows.append(row)
    rows.sort(key=lambda r: r["steps"])
    return rows


# -- acting -------------------------------------------------------------------------------------
class PPOAgent:
    """A trained (Recurrent)PPO policy as a photographer: ``run_vec`` for batched evaluation,
    ``run_episode`` for the single-env API. ``model`` is an SB3 policy (what :func:`load_agent`
    rebuilds from a file) or an SB3 algorithm (anything with ``predict``). The LSTM state and
    ``episode_start`` are passed on every call (forgetting either makes RecurrentPPO act on a
    stale or zero memory)."""

    def __init__(self, model, name: str = "autophoto", deterministic: bool = False, scorer_hash: str | None = None):
        self.model, self.name, self.deterministic = model, name, bool(deterministic)
        self.recurrent = hasattr(getattr(model, "policy", model), "lstm_actor")
        # the aesthetic model whose features the policy was trained on (None: unknown)
        self.scorer_hash = scorer_hash

    def reseed(self, seed: int) -> None:
        """Seed the RNG that sampled actions come from (SB3 samples with torch's global RNG)."""
        import torch

        torch.manual_seed(int(seed))

    def act(self, obs, state, episode_start):
        """One batched decision: ``(actions, new_state)``; obs (N, D), episode_start (N,) bool."""
        obs = np.asarray(obs, dtype=np.float32)
        if self.recurrent:
            a, st = self.model.predict(obs, state=state, episode_start=np.asarray(episode_start, dtype=bool),
                                       deterministic=self.deterministic)
            return a, st
        a, _ = self.model.predict(obs, deterministic=self.deterministic)
        return a, None

    def run_episode(self, env, budget=None, rng=None) -> dict:
        """Photograph one episode of an already reset ``env`` (budget ignored: the agent decides
        when to CAPTURE; the env's 100-action cap forces it in evaluation mode)."""
        from ..constants import CAPTURE_ACTION

        obs = env.obs
        state, start = None, np.ones(1, dtype=bool)
        while True:
            a, state = self.act(obs[None], state, start)
            start = np.zeros(1, dtype=bool)
            obs, _, term, trunc, info = env.step(int(a[0]))
            if term or trunc:
                info = dict(info)
                info.update(probes=0, budget_actions=info["steps"] - 1 if int(a[0]) == CAPTURE_ACTION else
                            info["steps"], budget_rule="agent", budget_limit=env.max_actions)
                return info

    def run_vec(self, vec, starts) -> list[dict]:
        """Run one episode per start state on a ``BatchedAutoPhotoVecEnv`` in eval mode, the N
        sub-environments in parallel (one CNN and one policy forward per step); infos in the
        order of ``starts``."""
        import zlib

        # sampled actions come from an RNG: seed it from the start states, so the same starts
        # give the same episodes (evaluation JSON is reproducible, resumed or not)
        self.reseed(zlib.crc32(repr([(tuple(s["scene"]), tuple(s["pose"])) for s in starts]).encode()))
        n = vec.num_envs
        assign = [list(range(i, len(starts), n)) for i in range(n)]
        for i, env in enumerate(vec.envs):
            env.set_start_states([starts[j] for j in assign[i]] or [starts[0]])
        obs = np.stack([env.reset()[0] for env in vec.envs])
        done_count = [0] * n
        results: list = [None] * len(starts)
        state, start = None, np.ones(n, dtype=bool)
        while any(done_count[i] < len(assign[i]) for i in range(n)):
            a, state = self.act(obs, state, start)
            obs, _, dones, infos = vec.step(a)
            start = np.asarray(dones, dtype=bool)
            for i in range(n):
                if dones[i] and done_count[i] < len(assign[i]):
                    info = dict(infos[i])
                    info.pop("terminal_observation", None)
                    info.update(probes=0, budget_actions=info["steps"] - (0 if info.get("forced_capture") else 1),
                                budget_rule="agent", budget_limit=vec.envs[i].max_actions)
                    results[assign[i][done_count[i]]] = info
                    done_count[i] += 1
        return results


def _run_scorer_hash(path: Path) -> str | None:
    """The aesthetic model recorded by the training run a checkpoint file belongs to."""
    run = path.parent.parent if path.parent.name == "checkpoints" else path.parent
    state = run / "checkpoints" / "state.json"
    if not state.exists():
        return None
    try:
        return json.loads(state.read_text()).get("scorer_hash")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError) as e:
        raise CheckpointError(f"{state} is corrupt ({e}); delete it or restore it") from None


def load_agent(path=None, device: str = "cpu", deterministic: bool = False, name: str = "autophoto") -> PPOAgent:
    """Load an agent (default: the shipped agent, ``weights/agent-cpu.pt``): an agent file, a training
    checkpoint (``latest.pt``, ``final.pt``) or an SB3 zip, which is read through its
    ``policy.pth`` tensors only. Nothing is unpickled; a file with a card is first checked
    against the card's SHA-256. Clear errors for a missing, corrupt or foreign file."""
    from ..cards import read_card

    if path is None:
        path = shipped("agent")
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"no agent at {path}; train one with `autophoto train --preset cpu --out DIR` "
                               "or pass --agent PATH")
    policy, scorer_hash = network.read_agent_file(path)
    if scorer_hash is None:
        card = read_card(path, required=False)
        scorer_hash = getattr(card, "aesthetic_hash", None) if card else _run_scorer_hash(path)
    return PPOAgent(policy.to(device), name=name, deterministic=deterministic, scorer_hash=scorer_hash)


def export_sb3(agent, path) -> Path:
    """Write an agent (a :class:`PPOAgent`, or a path :func:`load_agent` reads) as an SB3 zip for
    ``RecurrentPPO.load`` (fp32). autophoto itself never loads such zips' pickled members."""
    agent = agent if isinstance(agent, PPOAgent) else load_agent(agent)
    return network.export_sb3(getattr(agent.model, "policy", agent.model), path)


package_versions = versions  # the old name (autophoto.versions holds the one record)


def _start_wall_s(init: dict) -> float:
    """Training seconds of a fine-tune's start: recorded with it, else read from the start's file
    when it is still there unchanged (runs started before the record held it), else 0."""
    if "wall_s" in init:
        return float(init["wall_s"])
    from .._io import sha256_file

    path = Path(init["path"])
    if path.is_file() and sha256_file(path) == init.get("sha256"):
        return float(json.loads(network.read_checkpoint(path)["counters"]["state_json"]).get("wall_s", 0.0))
    return 0.0


def _agent_what(spec) -> str:
    """The card's one-line description of an agent of ``spec``."""
    net = ("RecurrentPPO (sb3-contrib) policy, features -> FC 512 -> LSTM 256 -> FC 256 x2" if spec.lstm else
           "PPO policy without memory (the w/o-LSTM ablation: an MLP of the same widths), features -> FC 512 "
           "-> FC 256 x3")
    return (f"AutoPhoto agent: {net} -> heads FC 128, {spec.n_actions} actions; fp16 weights and a policy spec, "
            "tensors only (load with autophoto.agents.ppo.load_agent; autophoto.agents.ppo.export_sb3 writes an "
            "SB3 zip)")


def ship(run_dir, dest=SHIPPED_AGENT, metrics: dict | None = None, command: str | None = None,
         notes: str | None = None, aesthetic_model: str = "autophoto/weights/aesthetic-cpu.pt",
         source_run=None, choices_made_on: str | None = None) -> Path:
    """Write ``run_dir/final.pt`` as an agent file (fp16 weights, no optimiser; tensors plus
    JSON) to ``dest`` with a JSON card: command, config, seed, steps, wall time, learning curve,
    metrics (Table II), versions and the file's SHA-256. ``aesthetic_model``: the weights whose
    features it was trained on, as the card names them; ``choices_made_on``: the split its recipe
    choices (budget, levers) were made on.

    A fine-tune (a run trained ``--init-from`` another run's checkpoint) is shipped with its whole
    history: ``steps`` and ``wall_minutes`` count the start's too, ``init_from`` names the start
    (path, SHA-256, steps), and with ``source_run`` (the start's run folder) the learning curve is
    the start's up to its steps followed by the fine-tune's.

    Re-shipping the same run (same command, steps and aesthetic model) keeps the metrics and
    notes already recorded in ``dest``'s card; a new run starts with ``metrics`` (default none:
    record its Table II with ``autophoto evaluate --record-cards``) and ``notes``. Written by
    :func:`autophoto.cards.ship` (never over a file autophoto did not ship)."""
    import torch

    from .._io import read_json
    from ..cards import read_card
    from ..cards import ship as ship_artifact

    run_dir, dest = Path(run_dir), Path(dest)
    cfg = AgentConfig.from_json(read_json(run_dir / "config.json", "configuration of a training run"))
    final = run_dir / "final.pt"
    if not final.exists():
        raise MissingFileError(f"{final} missing: finish the run first (autophoto train ... --out {run_dir} --resume)")
    try:
        state = json.loads(network.read_checkpoint(final)["counters"]["state_json"])
    except (KeyError, TypeError, json.JSONDecodeError) as e:
        raise CheckpointError(f"{final} holds no run state ({e}); finish the run again (--resume)") from None
    policy, _ = network.read_agent_file(final)
    curve = read_progress(run_dir)
    init = state.get("init_from")
    steps, wall_s = int(state["num_timesteps"]), float(state["wall_s"])
    if init:
        steps, wall_s = steps + int(init["num_timesteps"]), wall_s + _start_wall_s(init)
        curve = [{**r, "steps": r["steps"] + init["num_timesteps"]} for r in curve]
        if source_run is not None:
            curve = [r for r in read_progress(source_run) if r["steps"] <= init["num_timesteps"]] + curve
    elif source_run is not None:
        raise InputError(f"source_run is for a fine-tune, but {run_dir} was trained from scratch")
    step = max(1, len(curve) // 150)
    old = read_card(dest, required=False)
    command = command or f"autophoto train --preset {cfg.preset} --out {run_dir}"
    same_run = old is not None and (old.command, getattr(old, "steps", None), getattr(old, "aesthetic_hash", None)) == (
        command, steps, state.get("scorer_hash"))
    old_metrics, old_notes = (old.metrics, old.notes) if same_run else ({}, None)
    card = {
        "artifact": dest.name,
        "what": _agent_what(network.spec_of(policy)),
        "format": network.AGENT_FORMAT,
        "policy": network.spec_of(policy).to_json(),
        "command": command,
        "config": cfg.to_json(),
        "seed": cfg.seed,
        "steps": steps,
        "wall_minutes": round(wall_s / 60, 1),
        "data": {"scenes": [list(k) for k in cfg.scene_keys()], "bank_size": cfg.env.bank_size},
        "aesthetic_model": str(aesthetic_model),
        "aesthetic_hash": state.get("scorer_hash"),
        "learning_curve": curve[::step] + ([curve[-1]] if curve and (len(curve) - 1) % step else []),
        "metrics": metrics if metrics is not None else old_metrics,
        "versions": package_versions(),
    }
    if choices_made_on:
        card["choices_made_on"] = str(choices_made_on)
    if init:
        card["init_from"] = {k: init[k] for k in ("path", "sha256", "num_timesteps") if k in init}
        if source_run is not None:
            card["init_from"]["run"] = str(source_run)
    if notes or old_notes:
        card["notes"] = str(notes or old_notes)
    payload = network.agent_file_payload(policy, scorer_hash=state.get("scorer_hash"))
    return ship_artifact("agent", lambda f, _card: torch.save(payload, f), dest, card)


__all__ = ["record_metrics", "AgentConfig", "PRESETS", "preset", "policy_kwargs", "make_env", "make_model", "train", "PPOAgent",
           "load_agent", "export_sb3", "CheckpointError", "SHIPPED_AGENT", "ship", "package_versions",
           "read_progress"]
