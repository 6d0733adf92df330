"""AutoPhotoEnv: episode rules, fixed start states, the two checkers, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import autophoto  # noqa: F401
import autophoto.env  # noqa: F401  (registers AutoPhoto-v0)
from autophoto.env.photo_env import AutoPhotoEnv, Counter
from autophoto.world.navigation import Pose

SCENES = [("apartments", 1000), ("apartments", 1001)]


def _env(scorer, tmp_path, **kw):
    base = dict(scenes=SCENES, scorer=scorer, bank_size=60, bank_cache=tmp_path, size=32)
    base.update(kw)
    return AutoPhotoEnv(**base)


@pytest.mark.slow
def test_spaces_and_features(scorer, tmp_path):
    env = _env(scorer, tmp_path)
    obs, info = env.reset(seed=0)
    assert env.action_space.n == 9 and obs.dtype == np.float32 and obs.shape == (8 + 16 + 32 + 64,)
    assert {"tau", "start_pose", "start_score", "scene", "trajectory"} <= set(info)
    last = _env(scorer, tmp_path, features="last", n_actions=5)
    assert last.reset(seed=0)[0].shape == (64,) and last.action_space.n == 5
    env.close()
    last.close()


def test_capture_reward_against_tau(scorer, tmp_path):
    env = _env(scorer, tmp_path)
    env.reset(seed=1)
    obs, r, term, trunc, info = env.step(3)
    assert term and not trunc and r == (1.0 if info["score"] > info["tau"] else -1.0)
    assert info["success"] == (info["final_score"] > info["tau"]) and info["steps"] == 1
    env.close()


@pytest.mark.slow
def test_training_truncates_and_evaluation_forces_capture(scorer, tmp_path):
    env = _env(scorer, tmp_path, max_actions=5)
    env.reset(seed=2)
    rewards = [env.step(5) for _ in range(5)]
    assert [x[3] for x in rewards] == [False] * 4 + [True] and rewards[-1][1] == -1.0
    ev = _env(scorer, tmp_path, max_actions=5, mode="eval")
    ev.reset(seed=2)
    outs = [ev.step(5) for _ in range(5)]
    assert [o[2] for o in outs] == [False] * 4 + [True] and outs[-1][4]["forced_capture"]
    assert outs[-1][1] in (1.0, -1.0)
    env.close()
    ev.close()


def test_move_reward_terms_and_shared_zeta(scorer, tmp_path):
    z = Counter()
    env = _env(scorer, tmp_path, zeta=z)
    env.reset(seed=3)
    phi0 = env.phi
    _, r, *_ = env.step(1)
    assert r == pytest.approx(env.phi - phi0 + 0.1 * 0.9999**0 - 0.0)
    phi1 = env.phi
    _, r2, *_ = env.step(2)
    assert r2 == pytest.approx(env.phi - phi1 + 0.1 * 0.9999**1 - 0.005)
    assert z.value == 2
    env.close()


@pytest.mark.slow
def test_fixed_start_states_reproduce_exactly(scorer, tmp_path):
    starts = [{"scene": SCENES[1], "pose": Pose(2.0, 2.0, 90)}, (SCENES[0], (3.0, 2.0, 0))]
    a = _env(scorer, tmp_path, mode="eval", start_states=starts)
    b = _env(scorer, tmp_path, mode="eval", start_states=starts)
    for _ in range(2):
        oa, ia = a.reset()
        ob, ib = b.reset()
        assert np.array_equal(oa, ob) and ia["start_pose"] == ib["start_pose"] and ia["tau"] == ib["tau"]
    assert ia["scene"] == "apartments/1000"
    a.close()
    b.close()


@pytest.mark.slow
def test_resampling_only_in_training(scorer, tmp_path):
    tr = _env(scorer, tmp_path)
    lows = []
    for s in range(6):
        tr.reset(seed=s)
        lows.append(tr.start["score"] >= tr.bank.scene_mean - tr.bank.scene_std)
    assert np.mean(lows) > 0.8
    tr.close()


def test_collisions_leave_the_agent_in_place(scorer, tmp_path):
    env = _env(scorer, tmp_path)
    env.reset(seed=4)
    for _ in range(60):
        before = env.pose
        _, _, term, trunc, info = env.step(0)
        if info["collisions"]:
            assert env.pose == before
            break
    assert info["collisions"] >= 1
    env.close()


def test_bad_input(scorer, tmp_path):
    with pytest.raises(ValueError, match="unknown split"):
        AutoPhotoEnv(split="nope/x", scorer=scorer)
    with pytest.raises(ValueError, match="features"):
        _env(scorer, tmp_path, features="middle")
    env = _env(scorer, tmp_path, n_actions=5)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="outside"):
        env.step(7)
    with pytest.raises(ValueError, match="invalid action"):
        env.step(12)
    env.close()


@pytest.mark.slow
def test_gymnasium_and_sb3_checkers(scorer, tmp_path):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = _env(scorer, tmp_path)
    check_env(env, skip_render_check=True)
    sb3_check(_env(scorer, tmp_path), warn=True)
    assert env.render().shape == (32, 32, 3)
    env.close()


@pytest.mark.slow
def test_scene_switching_and_registration(scorer, tmp_path):
    import gymnasium as gym

    env = _env(scorer, tmp_path, scene_switch=2)
    env.reset(seed=0)
    names = [env.scene.name]
    for _ in range(4):
        env.reset()
        names.append(env.scene.name)
    assert names[0] == names[1] and names[1] != names[2] and names[2] == names[3] != names[4]
    env.close()
    made = gym.make("AutoPhoto-v0", scenes=SCENES, scorer=scorer, bank_size=60, bank_cache=tmp_path, size=32)
    assert made.reset(seed=0)[0].shape == (120,)
    made.close()
