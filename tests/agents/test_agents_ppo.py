"""The AutoPhoto agent: network shape, training with checkpoints and resume, acting with state."""

from __future__ import annotations

import json

import numpy as np
import pytest

import autophoto  # noqa: F401
from autophoto.aesthetics.model import ModelPreset, Scorer, make_model
from autophoto.agents import ppo
from autophoto.agents.ppo import AgentConfig, CheckpointError, PPOAgent
from autophoto.env.config import EnvConfig
from autophoto.env.rewards import RewardConfig

SCENES = (("apartments", 1000), ("apartments", 1001))


def _cfg(**kw):
    env = dict(scenes=SCENES, bank_size=60, size=32, max_actions=12)
    env.update({k: kw.pop(k) for k in list(kw) if k in EnvConfig.field_names()})
    base = dict(preset="test", total_steps=64, n_envs=2, n_steps=16, n_minibatches=2, n_epochs=1,
                milestones=(32,), checkpoint_minutes=60.0)
    base.update(kw)
    return AgentConfig(env=EnvConfig(**env), **base)


def test_network_is_the_authors_shape(scorer, tmp_path):
    env = ppo.make_env(_cfg(), scorer=scorer, bank_cache=tmp_path)
    model = ppo.make_model(_cfg(), env, device="cpu")
    pol = model.policy
    lin = pol.features_extractor.net[0]
    assert (lin.in_features, lin.out_features) == (env.observation_space.shape[0], 512)
    assert pol.lstm_actor.hidden_size == 256 and pol.lstm_actor.input_size == 512
    assert pol.lstm_critic is None and pol.shared_lstm  # one LSTM for actor and critic, as the authors
    widths = [m.out_features for m in pol.mlp_extractor.policy_net if hasattr(m, "out_features")]
    assert widths == [256, 256, 128]
    assert pol.action_net.out_features == 9 and pol.value_net.out_features == 1
    assert model.batch_size == 16 and model.n_epochs == 1
    env.close()


def test_paper_preset_holds_reference_hyperparameters():
    p = ppo.preset("paper")
    assert (p.total_steps, p.n_envs, p.n_steps, p.learning_rate, p.ent_coef, p.gae_lambda) == (
        1_500_000, 8, 128, 2.5e-4, 0.01, 0.95)
    assert (p.n_epochs, p.clip_range, p.vf_coef, p.max_grad_norm, p.batch_size) == (4, 0.2, 0.5, 0.5, 128)
    scale = ppo.preset("paper-cpu")  # the paper's scale, the cpu update
    assert (scale.total_steps, scale.env.scenes, scale.env.split, scale.batch_size) == (
        1_500_000, None, "apartments/train", 512)
    assert ppo.PRESETS == {"paper": ppo.PAPER, "cpu": ppo.CPU, "paper-cpu": ppo.PAPER_CPU}
    assert len(scale.scene_keys()) == 61 and set(range(100_000, 1_500_001, 100_000)) <= set(scale.milestones)
    with pytest.raises(ValueError, match="known presets"):
        ppo.preset("gpu-huge")
    with pytest.raises(ValueError, match="minibatches"):
        AgentConfig(n_envs=3, n_steps=5, n_minibatches=2)


@pytest.mark.slow
def test_train_checkpoints_and_resumes(scorer, tmp_path, monkeypatch):
    out = tmp_path / "run"
    cfg = _cfg()
    model, state = ppo.train(cfg, out, scorer=scorer, bank_cache=tmp_path, device="cpu", progress=False)
    assert (out / "final.pt").exists() and (out / "checkpoints" / "latest.pt").exists()
    assert (out / "checkpoints" / "step_32.pt").exists() and state["milestones_saved"] == [32]
    assert not list(out.rglob("*.zip"))  # no pickled SB3 zips: tensors and JSON only
    saved = json.loads((out / "checkpoints" / "state.json").read_text())
    assert saved["num_timesteps"] == 64 and saved["zeta"] > 0
    assert saved["scorer_hash"] == scorer.hash  # the features the policy learned on
    rows = (out / "progress.csv").read_text().splitlines()
    assert len(rows) >= 2 and "time/total_timesteps" in rows[0]
    # a run already there is not overwritten silently
    with pytest.raises(CheckpointError, match="--resume"):
        ppo.train(cfg, out, scorer=scorer, bank_cache=tmp_path, device="cpu", progress=False)
    # another config cannot resume it
    with pytest.raises(CheckpointError, match="another config"):
        ppo.train(_cfg(ent_coef=0.5), out, resume=True, scorer=scorer, bank_cache=tmp_path, progress=False)
    # resuming with a larger budget continues from the checkpoint: steps and zeta go on, and the
    # environments are re-seeded past the steps done (new episodes, not a replay of the first)
    from autophoto.env.vector import BatchedAutoPhotoVecEnv

    seeds, seed_of = [], BatchedAutoPhotoVecEnv.seed

    def recording_seed(self, seed=None):
        seeds.append(seed)
        return seed_of(self, seed)

    monkeypatch.setattr(BatchedAutoPhotoVecEnv, "seed", recording_seed)
    model2, state2 = ppo.train(_cfg(total_steps=96), out, resume=True, scorer=scorer, bank_cache=tmp_path,
                               device="cpu", progress=False)
    assert 0 + 64 in seeds  # cfg.seed + the 64 steps done
    # the 64-step final.pt the continuation replaced is kept, and the milestone is the first copy
    kept = json.loads(ppo.network.read_checkpoint(out / "checkpoints" / "step_64.pt")["counters"]["state_json"])
    assert kept["num_timesteps"] == 64
    assert ppo.keep(out / "final.pt", out / "checkpoints" / "step_32.pt") is False
    first = json.loads(ppo.network.read_checkpoint(out / "checkpoints" / "step_32.pt")["counters"]["state_json"])
    assert first["num_timesteps"] == 32
    assert model2.num_timesteps == 96 and state2["zeta"] > saved["zeta"]
    assert state2["wall_s"] > saved["wall_s"]
    # the learning curve keeps both parts (SB3's CSV logger would truncate the first)
    assert (out / "progress.part1.csv").exists()
    steps = [r["steps"] for r in ppo.read_progress(out)]
    assert steps == sorted(steps) and steps[0] <= 32 and steps[-1] == 96


@pytest.mark.slow
def test_corrupt_checkpoint_gives_a_clear_error(scorer, tmp_path):
    out = tmp_path / "run"
    ppo.train(_cfg(total_steps=32), out, scorer=scorer, bank_cache=tmp_path, device="cpu", progress=False)
    (out / "checkpoints" / "latest.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="corrupt"):
        ppo.train(_cfg(total_steps=64), out, resume=True, scorer=scorer, bank_cache=tmp_path, progress=False)
    with pytest.raises(CheckpointError, match="corrupt"):
        ppo.load_agent(out / "checkpoints" / "latest.pt")
    with pytest.raises(FileNotFoundError, match="autophoto train"):
        ppo.load_agent(tmp_path / "nope.pt")


class _RecordingModel:
    """Stands in for RecurrentPPO: records the state and episode_start it is given."""

    class policy:  # noqa: N801 - mimics model.policy
        lstm_actor = object()

    def __init__(self, actions, by_start: bool = False):
        self.actions, self.calls, self.k, self.by_start = list(actions), [], 0, by_start

    def predict(self, obs, state=None, episode_start=None, deterministic=False):
        self.calls.append((None if state is None else state[0].copy(), np.array(episode_start)))
        if self.by_start:  # first action of an episode actions[0], then actions[1]
            a = np.where(np.asarray(episode_start, bool), self.actions[0], self.actions[1])
        else:
            a = np.array([self.actions[min(self.k, len(self.actions) - 1)]] * len(obs))
        self.k += 1
        new = (np.full((1, len(obs), 4), float(self.k)), np.full((1, len(obs), 4), float(self.k)))
        return a, new


def test_run_episode_passes_state_and_episode_start(scorer, tmp_path):
    from autophoto.env.photo_env import AutoPhotoEnv

    env = AutoPhotoEnv(scenes=SCENES, scorer=scorer, bank_size=60, bank_cache=tmp_path, size=32, mode="eval")
    env.reset(seed=0)
    m = _RecordingModel([5, 6, 5, 3])
    info = PPOAgent(m).run_episode(env)
    assert info["steps"] == 4 and "success" in info
    states = [c[0] for c in m.calls]
    starts = [bool(c[1][0]) for c in m.calls]
    assert starts == [True, False, False, False]
    assert states[0] is None and all(s is not None and s[0, 0, 0] == k + 1 for k, s in enumerate(states[1:]))
    env.close()


@pytest.mark.slow
def test_run_vec_marks_new_episodes_and_keeps_start_order(scorer, tmp_path):
    from autophoto.env.vector import BatchedAutoPhotoVecEnv
    from autophoto.evaluation.protocol import start_states

    vec = BatchedAutoPhotoVecEnv(2, scorer=scorer, scenes=[SCENES[0]], bank_size=60, bank_cache=tmp_path, size=32,
                                 mode="eval")
    starts = start_states(SCENES[0], 5, seed=0)
    m = _RecordingModel([0, 3], by_start=True)  # move forward once, then capture: every episode lasts 2 actions
    infos = PPOAgent(m).run_vec(vec, starts)
    assert [tuple(i["start_pose"]) for i in infos] == [tuple(s["pose"]) for s in starts]
    assert all(i["steps"] == 2 for i in infos)
    # episode_start is True exactly on the step after an episode ended (and at the very first)
    flags = [c[1].tolist() for c in m.calls]
    assert flags[0] == [True, True] and flags[1] == [False, False] and flags[2] == [True, True]
    vec.close()


def test_a_wrapper_that_drops_the_state_acts_differently(scorer, tmp_path):
    """With a real (random) recurrent policy, feeding the LSTM state back changes the action
    distribution versus a wrapper that forgets it: the test that state handling matters."""
    env = ppo.make_env(_cfg(n_envs=1, n_minibatches=1), scorer=scorer, bank_cache=tmp_path)
    model = ppo.make_model(_cfg(n_envs=1, n_minibatches=1), env, device="cpu")
    obs = env.reset()
    import torch as th

    def probs(state, start):
        o = th.as_tensor(obs)
        st = model.policy.initial_state if state is None else state
        dist, new = model.policy.get_distribution(o, st, th.as_tensor(start, dtype=th.float32))
        return dist.distribution.probs.detach().numpy(), new

    from sb3_contrib.common.recurrent.type_aliases import RNNStates  # noqa: F401

    h0 = (th.zeros(1, 1, 256), th.zeros(1, 1, 256))
    p1, s1 = probs(h0, [1.0])
    for _ in range(3):
        p_keep, s1 = probs(s1, [0.0])
    p_drop, _ = probs(h0, [1.0])
    assert not np.allclose(p_keep, p_drop, atol=1e-6)
    env.close()


@pytest.mark.slow
def test_export_sb3_loads_with_recurrent_ppo_and_acts_the_same(scorer, tmp_path):
    from sb3_contrib import RecurrentPPO

    out = tmp_path / "run"
    ppo.train(_cfg(total_steps=32, milestones=()), out, scorer=scorer, bank_cache=tmp_path, device="cpu",
              progress=False)
    agent = ppo.load_agent(out / "final.pt")
    z = ppo.export_sb3(agent, tmp_path / "exported.zip")
    model = RecurrentPPO.load(z, device="cpu")  # our own file: SB3's loader is fine here
    obs = np.random.default_rng(0).normal(size=(3, agent.model.observation_space.shape[0])).astype(np.float32)
    a1, s1 = model.predict(obs, state=None, episode_start=np.ones(3, bool), deterministic=True)
    a2, s2 = agent.model.predict(obs, state=None, episode_start=np.ones(3, bool), deterministic=True)
    assert (a1 == a2).all() and np.allclose(s1[0], s2[0])
    # and autophoto reads the exported zip back through its policy.pth tensors alone
    back = ppo.load_agent(z)
    a3, _ = back.model.predict(obs, state=None, episode_start=np.ones(3, bool), deterministic=True)
    assert (a3 == a1).all()


@pytest.mark.slow
def test_run_vec_is_reproducible_with_a_sampling_policy(scorer, tmp_path):
    import torch

    from autophoto.env.vector import BatchedAutoPhotoVecEnv
    from autophoto.evaluation.protocol import start_states

    env = ppo.make_env(_cfg(), scorer=scorer, bank_cache=tmp_path)
    model = ppo.make_model(_cfg(max_actions=12), env, device="cpu")
    env.close()
    starts = start_states(SCENES[0], 4, seed=1)
    runs = []
    for _ in range(2):
        torch.manual_seed(len(runs) * 99)  # whatever the global RNG was before
        vec = BatchedAutoPhotoVecEnv(2, scorer=scorer, scenes=[SCENES[0]], bank_size=60, bank_cache=tmp_path,
                                     size=32, mode="eval", max_actions=12)
        infos = PPOAgent(model, deterministic=False).run_vec(vec, starts)
        runs.append([(i["steps"], tuple(i["final_pose"])) for i in infos])
        vec.close()
    assert runs[0] == runs[1]


@pytest.mark.slow
def test_an_agent_refuses_another_aesthetic_model(scorer, tmp_path):
    import torch

    from autophoto.agents.baselines import make_baseline
    from autophoto.agents.common import check_scorer
    from autophoto.evaluation import protocol as P

    out = tmp_path / "run"
    ppo.train(_cfg(total_steps=32, milestones=()), out, scorer=scorer, bank_cache=tmp_path, device="cpu",
              progress=False)
    torch.manual_seed(1)
    other = Scorer(make_model(ModelPreset("tiny", 8, 32)))
    assert other.hash != scorer.hash
    # resuming on another model's features is refused, naming both models
    with pytest.raises(CheckpointError, match=f"aesthetic model {scorer.hash}"):
        ppo.train(_cfg(total_steps=64, milestones=()), out, resume=True, scorer=other, bank_cache=tmp_path,
                  progress=False)
    agent = ppo.load_agent(out / "final.pt")  # no card: the checkpoint says which model
    assert agent.scorer_hash == scorer.hash
    check_scorer(agent, scorer)
    check_scorer(make_baseline("random"), other)  # methods without features pass
    with pytest.raises(ValueError, match="retrain"):
        check_scorer(agent, other)
    with pytest.raises(ValueError, match=other.hash):
        P.evaluate({"autophoto": agent}, P.eval_config([SCENES[0]], bank_size=60, size=32, episodes_per_scene=1,
                                                       n_envs=1), scorer=other, bank_cache=tmp_path, progress=False)


@pytest.mark.slow
def test_ship_writes_a_card_and_does_not_inherit_another_runs_metrics(scorer, tmp_path):
    out = tmp_path / "run"
    ppo.train(_cfg(total_steps=32, milestones=()), out, scorer=scorer, bank_cache=tmp_path, device="cpu",
              progress=False)
    dest = tmp_path / "w" / "agent.pt"
    dest.parent.mkdir()
    ppo.ship(out, dest=dest, notes="first")
    card = json.loads(dest.with_suffix(".json").read_text())
    assert card["aesthetic_hash"] == scorer.hash and card["steps"] == 32 and card["metrics"] == {}
    assert card["command"] == f"autophoto train --preset test --out {out}" and card["notes"] == "first"
    assert ppo.load_agent(dest).scorer_hash == scorer.hash
    ppo.record_metrics(dest.with_suffix(".json"), {"table2": {"x": 1}})
    ppo.ship(out, dest=dest)  # the same run again: its recorded metrics and notes stay
    card = json.loads(dest.with_suffix(".json").read_text())
    assert card["metrics"] == {"table2": {"x": 1}} and card["notes"] == "first"
    ppo.ship(out, dest=dest, command="autophoto train --preset test --out elsewhere")  # another run: nothing stale
    card = json.loads(dest.with_suffix(".json").read_text())
    assert card["metrics"] == {} and "notes" not in card


@pytest.mark.slow
def test_a_fine_tune_starts_from_another_runs_checkpoint(scorer, tmp_path):
    from dataclasses import replace

    from autophoto.agents import network

    src = tmp_path / "src"
    # the source from another seed than the fine-tune's, so that ignoring the start would show
    ppo.train(_cfg(total_steps=32, milestones=(), seed=3), src, scorer=scorer, bank_cache=tmp_path, device="cpu",
              progress=False)
    src_state = json.loads((src / "checkpoints" / "state.json").read_text())
    # another reward, from the source's weights: steps count from 0, zeta carries over
    cfg = _cfg(total_steps=32, milestones=(), init_from=str(src / "final.pt")).with_env(
        {"reward.time_penalty_coef": 0.001})
    model, state = ppo.train(cfg, tmp_path / "ft", scorer=scorer, bank_cache=tmp_path, device="cpu", progress=False)
    assert model.num_timesteps == 32  # one rollout of this run, not the source's 32 + 32
    assert state["init_from"]["num_timesteps"] == 32 and state["init_from"]["zeta"] == src_state["zeta"]
    assert state["zeta"] > src_state["zeta"]  # the exploration counter went on from the source's
    assert len(state["init_from"]["sha256"]) == 64
    stored = json.loads((tmp_path / "ft" / "config.json").read_text())
    assert stored["init_from"] == str(src / "final.pt")
    # started from the source's weights, not fresh ones: one short update moves them only a little
    a = network.read_checkpoint(src / "final.pt")["state_dict"]
    b = network.read_checkpoint(tmp_path / "ft" / "final.pt")["state_dict"]
    other = replace(cfg, seed=1)  # a fresh start, for scale
    fresh = ppo.make_model(other, ppo.make_env(other, scorer=scorer, bank_cache=tmp_path)).policy.state_dict()
    k = "features_extractor.net.0.weight"
    assert (b[k] - a[k]).abs().max() < 0.1 * (fresh[k] - a[k]).abs().max()
    assert state["init_from"]["wall_s"] == pytest.approx(src_state["wall_s"])
    # shipped with its whole history: steps and wall time count the start's, one learning curve
    dest = tmp_path / "w" / "ft.pt"
    dest.parent.mkdir()
    ppo.ship(tmp_path / "ft", dest=dest, aesthetic_model="weights/x.pt", source_run=src)
    card = json.loads(dest.with_suffix(".json").read_text())
    assert card["steps"] == 64 and card["init_from"]["num_timesteps"] == 32 and card["init_from"]["run"] == str(src)
    assert card["wall_minutes"] == round((src_state["wall_s"] + state["wall_s"]) / 60, 1)
    assert card["aesthetic_model"] == "weights/x.pt" and card["config"]["init_from"] == str(src / "final.pt")
    steps = [r["steps"] for r in card["learning_curve"]]
    assert steps == sorted(steps) and steps[0] <= 32 < steps[-1] == 64
    with pytest.raises(ValueError, match="from scratch"):
        ppo.ship(src, dest=tmp_path / "w" / "src.pt", source_run=src)
    # a policy of another kind is refused before any environment is built
    with pytest.raises(CheckpointError, match="--no-lstm"):
        ppo.train(_cfg(lstm=False, init_from=str(src / "final.pt")), tmp_path / "mlp", scorer=scorer,
                  bank_cache=tmp_path, progress=False)
    assert not (tmp_path / "mlp").exists()
    # resuming the fine-tune needs the same start
    with pytest.raises(CheckpointError, match="another config"):
        ppo.train(_cfg(total_steps=32, milestones=(), init_from=str(src / "checkpoints" / "latest.pt")),
                  tmp_path / "ft", resume=True, scorer=scorer, bank_cache=tmp_path, progress=False)


def test_a_fine_tune_refuses_a_start_it_cannot_use(scorer, tmp_path):
    with pytest.raises(CheckpointError, match="no such file"):
        ppo.train(_cfg(init_from=str(tmp_path / "nope.pt")), tmp_path / "a", scorer=scorer, bank_cache=tmp_path,
                  progress=False)
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="training checkpoint"):
        ppo.train(_cfg(init_from=str(tmp_path / "junk.pt")), tmp_path / "b", scorer=scorer, bank_cache=tmp_path,
                  progress=False)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()  # refused before any work


# the paper-cpu preset's config exactly as the flat form (schema 1) of earlier versions wrote it
# (AgentConfig.to_json() before the env was nested; the runs/paper-cpu run's checkpoints hold it)
FLAT_PAPER_CPU = json.loads("""
    {"preset": "paper-cpu", "total_steps": 1500000, "n_envs": 8, "n_steps": 128, "n_minibatches": 2,
    "n_epochs": 4, "learning_rate": 0.00025, "gamma": 0.99, "gae_lambda": 0.95, "ent_coef": 0.01,
    "clip_range": 0.2, "vf_coef": 0.5, "max_grad_norm": 0.5, "split": "apartments/train", "scenes": [],
    "features": "multi", "n_actions": 9, "lstm": true, "score_diff": true, "exploration": true,
    "time_penalty": true, "bank_size": 2000, "size": 128, "max_actions": 100, "seed": 0,
    "checkpoint_minutes": 5.0, "milestones": [50000, 100000, 200000, 300000, 400000, 500000, 600000, 700000,
    800000, 900000, 1000000, 1100000, 1200000, 1300000, 1400000, 1500000], "batch_size": 512}
""")


def test_a_flat_config_migrates_to_the_equal_nested_one():
    from autophoto.env.config import SCHEMA, env_to_json

    nested = AgentConfig.migrate(FLAT_PAPER_CPU)
    assert nested["schema"] == SCHEMA and "split" not in nested and "batch_size" not in nested
    assert nested["env"] == json.loads(json.dumps(env_to_json(EnvConfig())))  # the whole split, the paper's env
    assert AgentConfig.from_json(FLAT_PAPER_CPU) == ppo.PAPER_CPU
    # what a resumed run compares: the stored config read as this version reads it
    assert AgentConfig.from_json(FLAT_PAPER_CPU).to_json() == ppo.PAPER_CPU.to_json()
    assert AgentConfig.migrate(nested) == nested  # the nested form is today's
    # the switches and the other settings of the flat form land in the env
    flat = {**FLAT_PAPER_CPU, "scenes": [["apartments", 3]], "features": "last", "n_actions": 5, "score_diff": False,
            "bank_size": 77, "env_settings": {"tau_k": 50, "reward.time_penalty_coef": 0.02}}
    env = AgentConfig.from_json(flat).env
    assert env == EnvConfig(scenes=(("apartments", 3),), features="last", n_actions=5, bank_size=77, tau_k=50,
                            reward=RewardConfig(score_diff=False, time_penalty_coef=0.02))
    with pytest.raises(ValueError, match="schema"):
        AgentConfig.from_json({**nested, "schema": 99})
