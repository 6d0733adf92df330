"""The environment's public contract: EnvConfig (the paper's defaults), an injected Observer, the
Scorer protocol, the public ``obs`` / ``closed`` / ``set_start_states`` / ``load_scene``, one
finish/capture path shared by the single and the batched env, and the vector env's ``reset_infos``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from autophoto.constants import CAPTURE_ACTION
from autophoto.env.config import EnvConfig
from autophoto.env.observe import Observer, ViewObserver
from autophoto.env.observe import Scorer as ScorerProtocol
from autophoto.env.photo_env import AutoPhotoEnv
from autophoto.env.rewards import RewardConfig
from autophoto.env.vector import BatchedAutoPhotoVecEnv, BatchedObserver

SCENE = ("apartments", 1000)


def _kw(bank_dir, **kw):
    return {"scenes": [SCENE], "bank_size": 60, "bank_cache": bank_dir, "size": 32, **kw}


class CountingObserver(ViewObserver):
    def __init__(self):
        self.observed, self.prefetched = [], []

    def observe(self, env, pose):
        self.observed.append(pose)
        return super().observe(env, pose)

    def prefetch(self, env, poses):
        self.prefetched.append(list(poses))


# --- EnvConfig -----------------------------------------------------------------------------------
def test_defaults_are_the_papers_setup():
    cfg = EnvConfig()
    assert cfg.tau_k == 100  # Sec. 6.2: tau from the K = 100 nearest sampled views
    assert cfg.bank_size == 2000  # Sec. 6.2: N = 2000 random views per scene
    assert cfg.max_actions == 100  # the authors' 100-action cap
    assert cfg.scene_switch == 250  # the authors' scene switch every 250 episodes
    assert cfg.n_actions == 9 and cfg.tau_radius == 2.0 and cfg.tau_rule == "knn"
    assert cfg.mode == "train" and cfg.features == "multi" and cfg.split == "apartments/train"
    assert cfg.reward == RewardConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.tau_k = 20


def test_legacy_keywords_build_the_config(scorer, bank_dir):
    env = AutoPhotoEnv(scorer=scorer, mode="eval", tau_k=7, **_kw(bank_dir))
    want = EnvConfig(scenes=(SCENE,), mode="eval", tau_k=7, bank_size=60, bank_cache=bank_dir, size=32)
    assert env.config == want and env.scene_keys == [SCENE] and env.tau_k == 7
    # a config plus keywords: the keywords override its fields
    env2 = AutoPhotoEnv(want, scorer=scorer, tau_k=9)
    assert env2.config == dataclasses.replace(want, tau_k=9)
    assert AutoPhotoEnv("apartments/test", scorer=scorer).config.split == "apartments/test"  # old positional split
    with pytest.raises(TypeError, match=r"unknown environment option\(s\) 'bank_sise'.*bank_size"):
        AutoPhotoEnv(scorer=scorer, bank_sise=60)
    with pytest.raises(ValueError, match="mode must be 'train' or 'eval'"):
        EnvConfig(mode="test")
    with pytest.raises(ValueError, match="n_actions must be 9 or 5"):
        AutoPhotoEnv(scorer=scorer, n_actions=7, **_kw(bank_dir))
    with pytest.raises(ValueError, match="no scenes"):
        AutoPhotoEnv(scorer=scorer, scenes=[])


@pytest.mark.slow
def test_config_and_keywords_give_the_same_episodes(scorer, bank_dir):
    cfg = EnvConfig(scenes=(SCENE,), bank_size=60, bank_cache=bank_dir, size=32)
    runs = []
    for env in (AutoPhotoEnv(cfg, scorer=scorer), AutoPhotoEnv(scorer=scorer, **_kw(bank_dir))):
        obs, _ = env.reset(seed=4)
        out = [obs]
        for a in (0, 5, 1, 0, 3):
            o, r, term, _, _ = env.step(a)
            out += [o, np.float32(r)]
            if term:
                break
        runs.append(out)
    assert all(np.array_equal(a, b) for a, b in zip(*runs))


def test_agent_config_derives_the_env_config():
    from autophoto.agents.ppo import PRESETS, AgentConfig

    cfg = PRESETS["cpu"].with_env({"reward.time_penalty": False, "bank_size": 77, "max_actions": 40})
    env_cfg = cfg.env_config(mode="eval", bank_cache="banks")
    assert env_cfg == dataclasses.replace(cfg.env, mode="eval", bank_cache="banks")
    assert env_cfg.scenes == tuple(cfg.scene_keys()) and env_cfg.mode == "eval" and env_cfg.bank_cache == "banks"
    assert env_cfg.reward == RewardConfig(time_penalty=False)
    assert (env_cfg.bank_size, env_cfg.max_actions, env_cfg.size, env_cfg.features, env_cfg.n_actions) == (
        77, 40, 128, "multi", 9)
    assert env_cfg.tau_k == 100 and env_cfg.scene_switch == 250  # the paper's
    assert AgentConfig.from_json(PRESETS["cpu"].to_json()) == PRESETS["cpu"]
    with pytest.raises(ValueError, match="mode.*not part of a stored configuration"):
        AgentConfig(env=EnvConfig(mode="eval"))  # set when the env is built
    # the shipped agent's card (the flat form of earlier versions) loads by migration, equals the
    # cpu preset and derives the paper's env
    import json

    from autophoto.agents.ppo import SHIPPED_AGENT

    card = json.loads(SHIPPED_AGENT.with_suffix(".json").read_text(encoding="utf-8"))
    shipped = AgentConfig.from_json(card["config"])  # the cpu preset, fine-tuned 200k more steps
    from dataclasses import replace

    assert shipped == replace(PRESETS["cpu"], total_steps=200_000, init_from=card["config"]["init_from"])
    assert shipped.env_config() == EnvConfig(scenes=tuple(shipped.scene_keys()), bank_cache="runs/banks")


# --- Observer and Scorer protocols ---------------------------------------------------------------
def test_scorers_and_observers_satisfy_the_protocols(scorer):
    assert isinstance(scorer, ScorerProtocol)
    assert isinstance(ViewObserver(), Observer) and isinstance(BatchedObserver(scorer, None), Observer)
    assert not isinstance(object(), ScorerProtocol)


def test_an_injected_observer_sees_every_view_and_the_prefetch_hint(scorer, bank_dir):
    obs = CountingObserver()
    env = AutoPhotoEnv(observer=obs, scorer=scorer, **_kw(bank_dir))
    env.reset(seed=1)
    assert obs.observed and obs.observed[-1] == env.pose  # a reset observes its start(s)
    n = len(obs.observed)
    env.step(0)
    assert obs.observed[n:] == [env.pose]
    env.prefetch([0, 1, 5])
    assert len(obs.prefetched) == 1 and 1 <= len(obs.prefetched[0]) <= 3
    env.close()


def test_vector_env_injects_its_observer_instead_of_patching(scorer, bank_dir):
    vec = BatchedAutoPhotoVecEnv(2, scorer=scorer, **_kw(bank_dir))
    for env in vec.envs:
        assert env.observer is vec.observer
        assert not {"_observe", "_observe_batch"} & set(vars(env))  # no method patched on the instance
    vec.seed(0)
    vec.reset()
    calls = vec.forward_calls
    vec.envs[0].prefetch([0, 1, 2])  # one batched forward through the vector env's observer
    assert vec.forward_calls == calls + 1
    vec.close()


# --- public state ---------------------------------------------------------------------------------
def test_obs_closed_and_start_states_are_public(scorer, bank_dir):
    env = AutoPhotoEnv(scorer=scorer, mode="eval", **_kw(bank_dir))
    assert env.obs is None and not env.closed
    o, _ = env.reset(seed=0)
    assert np.array_equal(env.obs, o) and env.obs is not env.obs  # a copy each time
    o, *_ = env.step(0)
    assert np.array_equal(env.obs, o)
    env.load_scene(SCENE)
    rng = np.random.default_rng(0)
    starts = [{"scene": SCENE, "pose": env.nav.sample_pose(rng)} for _ in range(3)]
    env.set_start_states(starts)
    assert [env.reset()[1]["start_pose"] for _ in range(4)] == [s["pose"] for s in starts + starts[:1]]
    env.set_start_states(starts[1:])  # restarts at the first of the new list
    assert env.reset()[1]["start_pose"] == starts[1]["pose"]
    env.set_start_states(None)
    assert env.start_states is None
    env.close()
    assert env.closed


# --- one finish/capture path ------------------------------------------------------------------------
def _walk_then_capture(env, step, rng):
    """A few moves, tau set between the start's and the current view's scores (so the two views
    give opposite rewards), then CAPTURE: ``(reward, info, phi before the capture)``."""
    for _ in range(80):
        step(int(rng.choice([0, 1, 2, 4, 5, 6])))
        if env.t >= 3 and abs(env.phi - env.start["score"]) > 1e-4:
            break
    assert abs(env.phi - env.start["score"]) > 1e-4, "every view scored like the start"
    env.tau = (env.phi + env.start["score"]) / 2
    phi = env.phi
    r, info = step(CAPTURE_ACTION)
    return r, info, phi


def test_capture_is_judged_on_the_current_view_single_and_batched(scorer, bank_dir):
    env = AutoPhotoEnv(scorer=scorer, mode="eval", **_kw(bank_dir))
    env.reset(seed=0)
    rng = np.random.default_rng(1)

    def single(a):
        _, r, *_, info = env.step(a)
        return r, info

    r, info, phi = _walk_then_capture(env, single, rng)
    assert info["steps"] > 1 and r == (1.0 if phi > env.tau else -1.0) and info["final_score"] == phi

    vec = BatchedAutoPhotoVecEnv(1, scorer=scorer, mode="eval", **_kw(bank_dir))
    vec.seed(0)
    vec.reset()
    e = vec.envs[0]

    def batched(a):
        _, rews, _, infos = vec.step(np.array([a]))
        return float(rews[0]), infos[0]

    r, info, phi = _walk_then_capture(e, batched, np.random.default_rng(2))
    assert info["steps"] > 1 and r == (1.0 if phi > info["tau"] else -1.0) and info["final_score"] == phi
    env.close()
    vec.close()


def test_vector_env_steps_through_the_envs_finish_path(scorer, bank_dir, monkeypatch):
    calls = []
    for name in ("finish_capture", "finish_move"):
        real = getattr(AutoPhotoEnv, name)

        def spy(self, *a, _real=real, _name=name):
            calls.append(_name)
            return _real(self, *a)

        monkeypatch.setattr(AutoPhotoEnv, name, spy)
    vec = BatchedAutoPhotoVecEnv(2, scorer=scorer, **_kw(bank_dir))
    vec.seed(0)
    vec.reset()
    vec.step(np.array([0, CAPTURE_ACTION]))
    assert calls == ["finish_capture", "finish_move"]  # phase 1 captures, phase 3 moves, one code path
    vec.close()


def test_vector_env_fills_reset_infos(scorer, bank_dir):
    vec = BatchedAutoPhotoVecEnv(2, scorer=scorer, **_kw(bank_dir))
    vec.seed(3)
    vec.reset()
    for i, env in enumerate(vec.envs):
        assert vec.reset_infos[i]["start_pose"] == env.start["pose"] and vec.reset_infos[i]["steps"] == 0
    before = vec.reset_infos[1]
    _, _, dones, _ = vec.step(np.array([0, CAPTURE_ACTION]))
    assert dones[1] and vec.reset_infos[1] is not before  # the auto-reset's info
    assert vec.reset_infos[1]["start_pose"] == vec.envs[1].start["pose"] == vec.envs[1].pose
    vec.close()


def test_choices_are_checked_when_the_config_is_made():
    from autophoto.env.config import CHOICES, EnvConfig
    from autophoto.env.settings import choices

    assert choices() == {k: tuple(v) for k, v in CHOICES.items()}
    assert {"mode", "features", "n_actions", "tau_rule", "render_mode"} <= set(CHOICES)
    for field, bad in (("tau_rule", "nearest"), ("render_mode", "human"), ("mode", "test")):
        with pytest.raises(ValueError, match=field):
            EnvConfig(**{field: bad})
    assert EnvConfig(tau_rule="radius").tau_rule == "radius"
