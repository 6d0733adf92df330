"""Every config field a user can set reaches the code: set to a non-default value, it shows on
the built object (the environment, the PPO model, the aesthetic training run).

Each config has a table ``field -> (non-default value, check)``; the test walks the dataclass's
fields and fails for a field the table does not cover, so a new field needs a check here. The
builds are tiny (16 px views, banks of a few views, a fake scorer whose score is the mean pixel,
a 5-iteration aesthetic run on a tiny CNN, an 8-step PPO run).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

import autophoto  # noqa: F401
from autophoto.constants import CAPTURE_ACTION
from autophoto.env.config import CHOICES, EnvConfig
from autophoto.env.photo_env import AutoPhotoEnv
from autophoto.env.rewards import RewardConfig
from autophoto.env.threshold import ViewBank, bank_file
from autophoto.world.navigation import Navigator
from autophoto.world.scenes import make_scene, split_seeds

KEY, KEY2 = ("apartments", 1000), ("apartments", 1001)
DIM = 4


class FakeModel:
    def feature_dim(self, layers="multi"):
        return DIM if layers == "multi" else DIM - 1


class FakeScorer:
    """score = mean pixel / 255; features: the channel means and the std (the last one dropped for 'last')."""

    hash = "fake-reach"
    model = FakeModel()

    def score(self, images):
        return np.array([float(np.mean(im)) / 255 for im in images], dtype=np.float32)

    def score_and_features(self, images, layers="multi"):
        s = self.score(images)
        f = np.array([[np.mean(im[..., c]) for c in range(3)] + [np.std(im)] for im in images], dtype=np.float32)
        return s, (f if layers == "multi" else f[:, :DIM - 1])


class Scripted:
    """An observer whose scores are the test's: the next value of ``phis`` (then the last)."""

    def __init__(self, phis):
        self.phis, self.calls = list(phis), 0

    def observe(self, env, pose):
        self.calls += 1
        p = self.phis[min(self.calls - 1, len(self.phis) - 1)]
        return float(p), np.full(env.observation_space.shape, p, np.float32), None

    def prefetch(self, env, poses):
        return None


def _knn_tau(bank, pose, k):
    d2 = (bank.poses[:, 0] - pose.x) ** 2 + (bank.poses[:, 1] - pose.y) ** 2
    s = bank.scores[np.argsort(d2, kind="stable")[:k]]
    return float(s.mean() + s.std())


def _radius_tau(bank, pose, r):
    d2 = (bank.poses[:, 0] - pose.x) ** 2 + (bank.poses[:, 1] - pose.y) ** 2
    s = bank.scores[d2 <= r * r]
    return float(s.mean() + s.std())


# ------------------------------------------------------------------------------ EnvConfig
@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """One env with every field but ``split`` and ``reward`` at a non-default value (mode eval)."""
    folder = tmp_path_factory.mktemp("reach-banks")
    cfg = EnvConfig(split="apartments/test", scenes=[KEY, KEY2], mode="eval", features="last", n_actions=5,
                    bank_size=12, bank_cache=folder, tau_rule="radius", tau_k=3, tau_radius=50.0, size=24,
                    scene_switch=1, max_actions=3, progress=True)
    env = AutoPhotoEnv(cfg, scorer=FakeScorer())
    yield env, folder
    env.close()


def _check_split(env, folder, capfd):
    other = AutoPhotoEnv(EnvConfig(split="apartments/test"), scorer=FakeScorer())
    fam, seeds = split_seeds("apartments/test")
    assert other.scene_keys == [(fam, s) for s in seeds] != AutoPhotoEnv(scorer=FakeScorer()).scene_keys
    assert env.scene_keys == [KEY, KEY2]  # scenes win over the split


def _check_mode(env, folder, capfd):
    env.reset(seed=0)
    outs = [env.step(1) for _ in range(3)]  # evaluation: the 3rd action is a forced CAPTURE, never a truncation
    assert [o[2] for o in outs] == [False, False, True] and not any(o[3] for o in outs)
    assert outs[-1][4]["forced_capture"]


def _check_features(env, folder, capfd):
    assert env.observation_space.shape == (DIM - 1,)
    obs, _ = env.reset(seed=0)
    _, f = FakeScorer().score_and_features([env.render()], "last")
    np.testing.assert_allclose(obs, f[0], atol=1e-4)


def _check_n_actions(env, folder, capfd):
    assert env.action_space.n == 5
    env.reset(seed=0)
    with pytest.raises(ValueError, match="outside this environment's 5 actions"):
        env.step(5)


def _check_bank_size(env, folder, capfd):
    env.reset(seed=0)
    assert len(env.bank) == 12


def _check_bank_cache(env, folder, capfd):
    env.reset(seed=0)
    assert bank_file(folder, env.scene, FakeScorer.hash, 12, 0).is_file()


def _check_tau_rule_and_radius(env, folder, capfd):
    _, info = env.reset(seed=0)
    # radius 50 m holds all 12 samples: the scene-wide mean + std; the default 2 m would give another tau
    assert info["tau"] == pytest.approx(_radius_tau(env.bank, info["start_pose"], 50.0), abs=1e-9)
    assert info["tau"] == pytest.approx(env.bank.scene_tau, abs=1e-9)
    assert abs(info["tau"] - _knn_tau(env.bank, info["start_pose"], 3)) > 1e-6


def _check_size(env, folder, capfd):
    env.reset(seed=0)
    assert env.render().shape == (24, 24, 3)


def _check_scene_switch(env, folder, capfd):
    names = [env.reset(seed=0)[1]["scene"]] + [env.reset()[1]["scene"] for _ in range(3)]
    assert names[0] != names[1] and names[0] == names[2] and names[1] == names[3]  # a switch every episode


def _check_render_mode(env, folder, capfd):
    assert CHOICES["render_mode"] == ("rgb_array",)  # the one value: the env declares and uses it
    assert env.render_mode == "rgb_array" and env.metadata["render_modes"] == ["rgb_array"]


def _check_progress(env, folder, capfd):
    capfd.readouterr()
    fresh = AutoPhotoEnv(dataclasses.replace(env.config, bank_size=5, scene_switch=250), scorer=FakeScorer())
    fresh.reset(seed=0)  # builds a bank of 5 (not cached yet): with its progress bar
    err = capfd.readouterr().err
    assert f"bank {fresh.scene.name}" in err
    fresh.close()
    quiet = AutoPhotoEnv(dataclasses.replace(env.config, bank_size=4, scene_switch=250, progress=False),
                         scorer=FakeScorer())
    quiet.reset(seed=0)
    assert "bank " not in capfd.readouterr().err
    quiet.close()


ENV_CHECKS = {
    "split": _check_split,
    "scenes": _check_split,
    "mode": _check_mode,
    "features": _check_features,
    "n_actions": _check_n_actions,
    "reward": None,  # test_reward_config_reaches_the_env_rewards (every RewardConfig field)
    "bank_size": _check_bank_size,
    "bank_cache": _check_bank_cache,
    "tau_rule": _check_tau_rule_and_radius,
    "tau_k": None,  # test_tau_k_reaches_the_env (the K-nearest rule)
    "tau_radius": _check_tau_rule_and_radius,
    "size": _check_size,
    "scene_switch": _check_scene_switch,
    "max_actions": _check_mode,
    "render_mode": _check_render_mode,
    "progress": _check_progress,
}


def test_the_env_table_covers_every_envconfig_field():
    assert set(ENV_CHECKS) == set(EnvConfig.field_names())
    assert set(REWARD_VALUES) == {f.name for f in dataclasses.fields(RewardConfig)}
    for f in dataclasses.fields(RewardConfig):  # every value the reward test sets is not the default
        assert REWARD_VALUES[f.name] != f.default, f.name


@pytest.mark.parametrize("name", [k for k, v in ENV_CHECKS.items() if v is not None])
def test_envconfig_field_reaches_the_built_env(built, name, capfd):
    env, folder = built
    ENV_CHECKS[name](env, folder, capfd)


# --- reward and tau_k: envs whose scores the test chooses (a hand-made bank in the cache)
@pytest.fixture(scope="module")
def start_and_bank(tmp_path_factory):
    scene = make_scene(*KEY)
    start = Navigator(scene).sample_pose(np.random.default_rng(5))
    # five samples around the start: the two nearest score 0.2 and 0.4 (tau with K = 2: 0.3 + 0.1),
    # the three nearest 0.2, 0.4, 0.9 (K = 3), all five mean 1.1
    offs = [(0.1, 0.0), (0.0, 0.2), (0.5, 0.0), (3.0, 0.0), (0.0, 4.0)]
    scores = [0.2, 0.4, 0.9, 2.0, 2.0]
    folder = tmp_path_factory.mktemp("reach-hand")
    bank = ViewBank(scene.name, scene.hash, FakeScorer.hash, [(start.x + a, start.y + b, 0) for a, b in offs], scores)
    bank.save(bank_file(folder, scene, FakeScorer.hash, 5, 0))
    return start, folder, bank


def _hand_env(start_and_bank, phis, **kw):
    start, folder, _ = start_and_bank
    cfg = EnvConfig(scenes=[KEY], bank_size=5, bank_cache=folder, size=16, **kw)
    return AutoPhotoEnv(cfg, Scripted(phis), scorer=FakeScorer())


def test_tau_k_reaches_the_env(start_and_bank):
    start, _, bank = start_and_bank
    for k, want in ((2, 0.3 + 0.1), (3, 0.5 + math.sqrt(((0.2 - 0.5) ** 2 + (0.4 - 0.5) ** 2 + 0.4**2) / 3))):
        env = _hand_env(start_and_bank, [0.0], tau_k=k)
        _, info = env.reset(options={"pose": start})
        assert info["tau"] == pytest.approx(want, abs=1e-12)
        env.close()
    env = _hand_env(start_and_bank, [0.0])  # the default K = 100 > N = 5: all five
    assert env.reset(options={"pose": start})[1]["tau"] == pytest.approx(bank.scene_tau, abs=1e-12)
    env.close()


REWARD_VALUES = {"score_diff": False, "exploration": False, "time_penalty": False, "exploration_scale": 0.3,
                 "exploration_decay": 0.5, "time_penalty_coef": 0.02, "success": 2.0, "failure": -3.0,
                 "truncation": -4.0}


def test_reward_config_reaches_the_env_rewards(start_and_bank):
    start, _, _ = start_and_bank
    on = RewardConfig(**{k: v for k, v in REWARD_VALUES.items() if not isinstance(v, bool)})
    # tau with K = 2 is 0.4; moves 0.0 -> 0.7 -> 0.2: dphi + 0.3 * 0.5^zeta - 0.02 * t
    env = _hand_env(start_and_bank, [0.0, 0.7, 0.2, 0.2], reward=on, tau_k=2, max_actions=3)
    env.reset(options={"pose": start})
    r1, r2, r3 = (env.step(5)[1] for _ in range(3))
    assert r1 == pytest.approx(0.7 + 0.3, abs=1e-12)
    assert r2 == pytest.approx(-0.5 + 0.3 * 0.5 - 0.02, abs=1e-12)
    assert r3 == -4.0  # the 3rd action: truncation
    env.close()
    env = _hand_env(start_and_bank, [0.5, 0.3], reward=on, tau_k=2)
    env.reset(options={"pose": start})
    assert env.step(CAPTURE_ACTION)[1] == 2.0  # 0.5 > tau 0.4
    env.reset(options={"pose": start})
    assert env.step(CAPTURE_ACTION)[1] == -3.0  # 0.3 <= 0.4
    env.close()
    off = RewardConfig(**{k: v for k, v in REWARD_VALUES.items() if isinstance(v, bool)})
    env = _hand_env(start_and_bank, [0.0, 0.7, 0.2], reward=off, tau_k=2)
    env.reset(options={"pose": start})
    assert [env.step(5)[1] for _ in range(2)] == [0.0, 0.0]  # no score difference, bonus or time penalty
    env.close()


# ------------------------------------------------------------------------------ AgentConfig
AGENT_VALUES = dict(preset="paper", total_steps=8, n_envs=1, n_steps=4, n_minibatches=2, n_epochs=1,
                    learning_rate=1e-3, gamma=0.9, gae_lambda=0.8, ent_coef=0.05, clip_range=0.3, vf_coef=0.25,
                    max_grad_norm=0.9, seed=3, checkpoint_minutes=0.0, milestones=(4,),
                    env=EnvConfig(scenes=(KEY,), features="last", n_actions=5, bank_size=6, size=16, max_actions=7,
                                  tau_k=3, reward=RewardConfig(score_diff=False, exploration=False,
                                                               time_penalty=False)))


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """An 8-step PPO run of a config with (nearly) every field at a non-default value; counts
    the checkpoints written."""
    from autophoto.agents import network, ppo

    out = tmp_path_factory.mktemp("reach-ppo")
    cfg = ppo.AgentConfig(**AGENT_VALUES)
    saved = []
    orig = network.save_checkpoint

    def counting(model, path, state):
        saved.append((path.name, int(model.num_timesteps)))
        return orig(model, path, state)

    network.save_checkpoint = counting
    try:
        torch.set_num_threads(1)
        model, state = ppo.train(cfg, out / "run", scorer=FakeScorer(), bank_cache=out / "banks", device="cpu",
                                 progress=False)
    finally:
        network.save_checkpoint = orig
    return cfg, model, state, saved, out / "run"


def _venv(model):
    return model.get_env().venv


AGENT_CHECKS = {
    "preset": lambda m, s, c, r: __import__("json").loads((r / "config.json").read_text())["preset"] == "paper",
    "total_steps": lambda m, s, c, r: m.num_timesteps == 8 and s["num_timesteps"] == 8,
    "n_envs": lambda m, s, c, r: m.n_envs == 1 and _venv(m).num_envs == 1,
    "n_steps": lambda m, s, c, r: m.n_steps == 4 and m.rollout_buffer.buffer_size == 4,
    "n_minibatches": lambda m, s, c, r: m.batch_size == 2,
    "n_epochs": lambda m, s, c, r: m.n_epochs == 1,
    "learning_rate": lambda m, s, c, r: m.learning_rate == 1e-3 and m.policy.optimizer.param_groups[0]["lr"] == 1e-3,
    "gamma": lambda m, s, c, r: m.gamma == 0.9 and m.rollout_buffer.gamma == 0.9,
    "gae_lambda": lambda m, s, c, r: m.gae_lambda == 0.8 and m.rollout_buffer.gae_lambda == 0.8,
    "ent_coef": lambda m, s, c, r: m.ent_coef == 0.05,
    "clip_range": lambda m, s, c, r: m.clip_range(1.0) == 0.3 and m.clip_range(0.0) == 0.3,
    "vf_coef": lambda m, s, c, r: m.vf_coef == 0.25,
    "max_grad_norm": lambda m, s, c, r: m.max_grad_norm == 0.9,
    # the training envs are built of cfg.env (its fields, in AGENT_ENV_CHECKS), mode 'train'
    "env": lambda m, s, c, r: _venv(m).envs[0].config == c.env_config(bank_cache=r.parent / "banks"),
    "lstm": None,  # test_agent_split_and_lstm_reach_the_built_objects
    "seed": lambda m, s, c, r: m.seed == 3,
    "checkpoint_minutes": None,  # the checkpoint count, in test_agent_config_field_reaches_the_built_model
    "milestones": lambda m, s, c, r: (r / "checkpoints" / "step_4.pt").is_file() and s["milestones_saved"] == [4],
    "init_from": None,  # test_agent_init_from_is_read_before_any_work
    "env_workers": None,  # tests/env/test_env_workers.py: the workers' processes and actors, their pids and steps
}
#: the agent's env: what its fields set on the training envs and the model (every other EnvConfig
#: field's reach is checked on AutoPhotoEnv above)
AGENT_ENV_CHECKS = {
    "split": None,  # test_agent_split_and_lstm_reach_the_built_objects
    "scenes": lambda m, s, c, r: [e.scene_keys for e in _venv(m).envs] == [[KEY]],
    "features": lambda m, s, c, r: m.observation_space.shape == (DIM - 1,) and _venv(m).envs[0].features == "last",
    "n_actions": lambda m, s, c, r: m.action_space.n == 5 and m.policy.action_net.out_features == 5,
    "reward.score_diff": lambda m, s, c, r: _venv(m).envs[0].reward_cfg.score_diff is False,
    "reward.exploration": lambda m, s, c, r: _venv(m).envs[0].reward_cfg.exploration is False,
    "reward.time_penalty": lambda m, s, c, r: _venv(m).envs[0].reward_cfg.time_penalty is False,
    "bank_size": lambda m, s, c, r: len(_venv(m).envs[0].bank) == 6,
    "size": lambda m, s, c, r: _venv(m).envs[0].size == 16,
    "max_actions": lambda m, s, c, r: _venv(m).envs[0].max_actions == 7,
    "tau_k": lambda m, s, c, r: _venv(m).envs[0].tau_k == 3,  # one of the others
}


def test_the_agent_table_covers_every_agentconfig_field():
    from autophoto.agents.ppo import AgentConfig

    names = {f.name for f in dataclasses.fields(AgentConfig)}
    assert set(AGENT_CHECKS) == names
    assert set(AGENT_VALUES) | {"lstm", "init_from", "env_workers"} == names
    for f in dataclasses.fields(AgentConfig):
        if f.name in AGENT_VALUES:
            default = f.default if f.default_factory is dataclasses.MISSING else f.default_factory()
            assert AGENT_VALUES[f.name] != default, f.name
    # the env's fields that a training run sets apart (the runtime ones are the run's own)
    env, base = AGENT_VALUES["env"], EnvConfig()
    for key in AGENT_ENV_CHECKS:
        head, _, sub = key.partition(".")
        if AGENT_ENV_CHECKS[key] is not None:
            a, b = getattr(env, head), getattr(base, head)
            assert (getattr(a, sub) != getattr(b, sub)) if sub else a != b, key


@pytest.mark.parametrize("name", [k for k, v in AGENT_CHECKS.items() if v is not None] + ["checkpoint_minutes"])
def test_agent_config_field_reaches_the_built_model(trained, name):
    cfg, model, state, saved, run = trained
    if name == "checkpoint_minutes":
        # 0 minutes: a checkpoint at every rollout start (steps 0 and 4) besides the end's and final.pt;
        # the default 5 minutes would write only the milestone's (step 4) and the end's
        assert saved == [("latest.pt", 0), ("latest.pt", 4), ("latest.pt", 8), ("final.pt", 8)]
        return
    assert AGENT_CHECKS[name](model, state, cfg, run), name


@pytest.mark.parametrize("name", [k for k, v in AGENT_ENV_CHECKS.items() if v is not None])
def test_agent_env_field_reaches_the_built_model(trained, name):
    cfg, model, state, saved, run = trained
    assert AGENT_ENV_CHECKS[name](model, state, cfg, run), name


def test_agent_split_and_lstm_reach_the_built_objects(tmp_path):
    from sb3_contrib import RecurrentPPO
    from stable_baselines3 import PPO

    from autophoto.agents import ppo

    fam, seeds = split_seeds("apartments/val")
    cfg = ppo.AgentConfig(env=EnvConfig(split="apartments/val", bank_size=4, size=16), n_envs=1, n_steps=4,
                          n_minibatches=1, lstm=False)
    assert cfg.env_config(bank_cache=None).scene_keys() == [(fam, s) for s in seeds]
    env = ppo.make_env(cfg, scorer=FakeScorer(), bank_cache=tmp_path)
    assert env.venv.envs[0].scene_keys == [(fam, s) for s in seeds]
    model = ppo.make_model(cfg, env, device="cpu")
    assert isinstance(model, PPO) and not isinstance(model, RecurrentPPO)
    assert not hasattr(model.policy, "lstm_actor")
    assert isinstance(ppo.make_model(dataclasses.replace(cfg, lstm=True), env, device="cpu"), RecurrentPPO)
    env.close()


def test_agent_init_from_is_read_before_any_work(tmp_path):
    from autophoto.agents import ppo
    from autophoto.errors import CheckpointError

    cfg = ppo.AgentConfig(**{**AGENT_VALUES, "init_from": str(tmp_path / "nowhere.pt")})
    with pytest.raises(CheckpointError, match="--init-from .*nowhere.pt: no such file"):
        ppo.train(cfg, tmp_path / "run", scorer=FakeScorer(), bank_cache=tmp_path, device="cpu", progress=False)
    assert not (tmp_path / "run").exists()


# ------------------------------------------------------------------------------ TrainConfig (aesthetics)
class _Pairs:
    """A dataset of image pairs: records every call (n, the rng's next draw) and what it returned."""

    def __init__(self, name, log):
        self.name, self.log = name, log

    def sample_pairs(self, n, rng):
        base = np.zeros((12, 12, 3), np.uint8)
        base[:, :4] = 200  # left-heavy: a flip is visible
        pairs = [(base.copy(), (base // 2).copy()) for _ in range(n)]
        self.log.append((self.name, n, pairs))
        return pairs


TRAIN_VALUES = dict(preset="paper", iterations=5, batch_pairs=2, lr=0.01, weight_decay=0.3, warmup=2,
                    final_lr_frac=0.2, seed=7, mode="ven", p_cpc=1.0, checkpoint_every=2, checkpoint_every_s=1e9,
                    log_every=2, threads=1, hflip=False, init="x", lam=0.5, lam_sim=0.5, lam_expo=0.5)


def _spy_train(monkeypatch, tmp_path, **kw):
    """``train`` of a TrainConfig with ``kw``, every collaborator spied on: the model it makes (a
    tiny CNN of the preset asked for), the optimiser's settings and learning rate at each step,
    the checkpoints, the thread count, the images reaching the loss."""
    from autophoto.aesthetics import train as T
    from autophoto.aesthetics.model import ModelPreset
    from autophoto.aesthetics.model import make_model as real_make_model
    from autophoto.aesthetics.model import preprocess as real_pre

    seen = {"presets": [], "lrs": [], "opt": None, "ckpt": [], "threads": [], "loss_images": [], "losses": []}

    def make_model(preset):
        seen["presets"].append(preset)
        torch.manual_seed(0)
        return real_make_model(ModelPreset("tiny", 8, 32))

    class AdamW(torch.optim.AdamW):
        def __init__(self, params, **k):
            super().__init__(params, **k)
            seen["opt"] = k

        def step(self, *a, **k):
            seen["lrs"].append(self.param_groups[0]["lr"])
            return super().step(*a, **k)

    real_loss = T.aesthetic_loss_step

    def loss_step(model, a, b, **k):
        seen["loss_images"].append((a, b))
        seen["losses"].append(k["loss_fn"])
        return real_loss(model, a, b, **{**k, "preset": ModelPreset("tiny", 8, 32)})

    real_save = T._atomic_torch_save
    monkeypatch.setattr(T, "make_model", make_model)
    monkeypatch.setattr(torch.optim, "AdamW", AdamW)
    monkeypatch.setattr(T, "aesthetic_loss_step", loss_step)
    monkeypatch.setattr(T, "preprocess", lambda ims, preset, device=None: real_pre(ims, ModelPreset("tiny", 8, 32),
                                                                                    device))
    monkeypatch.setattr(T, "_atomic_torch_save", lambda obj, path: (seen["ckpt"].append(obj["iteration"]),
                                                                    real_save(obj, path)))
    monkeypatch.setattr(torch, "set_num_threads", lambda n: seen["threads"].append(n))

    log = []
    cfg = T.TrainConfig(**{"iterations": 5, "batch_pairs": 2, "warmup": 1, "checkpoint_every": 100,
                           "log_every": 1, **kw})
    res = T.train(cfg, _Pairs("cpc", log), _Pairs("ava", log), tmp_path / "run", progress=False)
    return cfg, res, seen, log


def test_the_train_table_covers_every_trainconfig_field():
    from autophoto.aesthetics.train import TrainConfig

    assert set(TRAIN_VALUES) == {f.name for f in dataclasses.fields(TrainConfig)}
    for f in dataclasses.fields(TrainConfig):
        assert TRAIN_VALUES[f.name] != f.default, f.name


def test_trainconfig_schedule_optimiser_seed_and_sources_reach_training(monkeypatch, tmp_path):
    from autophoto.aesthetics.model import PRESETS

    cfg, res, seen, log = _spy_train(monkeypatch, tmp_path, preset="paper", iterations=5, batch_pairs=2, lr=0.01,
                                     weight_decay=0.3, warmup=2, final_lr_frac=0.2, seed=7, p_cpc=1.0, threads=1)
    assert seen["presets"] == [PRESETS["paper"]]  # preset
    assert res.iterations == 5 and len(seen["lrs"]) == 5  # iterations
    assert [n for _, n, _ in log] == [2] * 5  # batch_pairs
    assert seen["opt"] == {"lr": 0.01, "weight_decay": 0.3}  # lr, weight_decay
    # warmup 2: 0.005, 0.01; then cosine over 3 iterations down to 20 %: t = 0, 1/3, 2/3
    want = [0.005, 0.01] + [0.01 * (0.2 + 0.8 * 0.5 * (1 + math.cos(math.pi * t))) for t in (0, 1 / 3, 2 / 3)]
    np.testing.assert_allclose(seen["lrs"], want, rtol=1e-12)
    assert {name for name, _, _ in log} == {"cpc"}  # p_cpc 1: never the AVA-like set
    assert seen["threads"] == [1]  # threads
    # seed: the run's generator is default_rng(7): its first draw decided the source, and the flips
    # (hflip, the default) came next: 4 draws for the 4 images of the first batch
    rng = np.random.default_rng(7)
    rng.random()
    flips = rng.random(4) < 0.5
    a, b = seen["loss_images"][0]
    base = log[0][2]
    for got, (x, _), f in zip(a, base, flips[:2]):
        np.testing.assert_array_equal(got, x[:, ::-1] if f else x)
    for got, (_, y), f in zip(b, base, flips[2:]):
        np.testing.assert_array_equal(got, y[:, ::-1] if f else y)
    assert flips.any() and not flips.all()  # seed 7 flips some: the check tells the seed apart


def test_trainconfig_p_cpc_zero_and_hflip_off(monkeypatch, tmp_path):
    cfg, res, seen, log = _spy_train(monkeypatch, tmp_path, p_cpc=0.0, hflip=False)
    assert {name for name, _, _ in log} == {"ava"}
    for (a, b), (_, _, pairs) in zip(seen["loss_images"], log):
        assert all(x is p[0] for x, p in zip(a, pairs)) and all(y is p[1] for y, p in zip(b, pairs))


def test_trainconfig_loss_weights_and_logging_reach_training(monkeypatch, tmp_path):
    cfg, res, seen, log = _spy_train(monkeypatch, tmp_path, lam=0.5, lam_sim=0.3, lam_expo=0.2, log_every=2,
                                     checkpoint_every=2)
    lf = seen["losses"][0]
    assert (lf.lam, lf.lam_sim, lf.lam_expo) == (0.5, 0.3, 0.2)
    assert [r["iteration"] for r in res.log] == [2, 4, 5]  # log_every 2 (and the last)
    for r in res.log:  # the logged loss is the weighted sum of the logged parts (eq. 3 with these weights)
        assert r["loss"] == pytest.approx(0.5 * r["rank"] + 0.5 * (0.3 * r["sim"] + 0.2 * r["expo"]), rel=1e-5)
    assert seen["ckpt"] == [2, 4, 5]  # checkpoint_every 2 (and the last)


def test_trainconfig_checkpoint_seconds_mode_and_init_reach_training(monkeypatch, tmp_path):
    cfg, res, seen, log = _spy_train(monkeypatch, tmp_path / "a", checkpoint_every_s=0.0)
    assert seen["ckpt"] == [1, 2, 3, 4, 5]  # every iteration: the seconds elapsed exceed 0
    cfg, res, seen, log = _spy_train(monkeypatch, tmp_path / "b", mode="ven")
    assert {name for name, _, _ in log} == {"cpc"} and seen["loss_images"] == []  # rank loss only, CPC only
    assert set(res.log[-1]) >= {"rank"} and "sim" not in res.log[-1]
    with pytest.raises(FileNotFoundError, match="nowhere.pt"):
        _spy_train(monkeypatch, tmp_path / "c", init=str(tmp_path / "nowhere.pt"))
