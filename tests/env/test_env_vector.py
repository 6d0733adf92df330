"""BatchedAutoPhotoVecEnv: equals N single AutoPhotoEnv, view cache, SB3 contract, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from autophoto.aesthetics.model import ModelPreset, Scorer, make_model
from autophoto.env.photo_env import AutoPhotoEnv, Counter
from autophoto.env.vector import BatchedAutoPhotoVecEnv, ViewCache

SCENES = [("apartments", 1000), ("apartments", 1001)]
N = 3
# 12 steps per env; CAPTURE (3) at different times exercises the auto-reset
ACTIONS = np.array([
    [1, 0, 5], [0, 3, 6], [3, 1, 0], [2, 5, 3], [5, 6, 1], [4, 0, 2],
    [7, 3, 8], [0, 2, 0], [6, 1, 3], [3, 8, 5], [1, 0, 4], [8, 3, 7],
])


def _kw(scorer, bank_dir, **kw):
    base = dict(scenes=SCENES, scorer=scorer, bank_size=60, bank_cache=bank_dir, size=32)
    base.update(kw)
    return base


def _vec(scorer, bank_dir, n=N, **kw):
    return BatchedAutoPhotoVecEnv(n, **_kw(scorer, bank_dir, **kw))


def _run_singles(scorer, bank_dir, seed, actions, **kw):
    zeta = Counter()
    envs = [AutoPhotoEnv(zeta=zeta, **_kw(scorer, bank_dir, **kw)) for _ in range(actions.shape[1])]
    obs0 = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(envs)])
    traj = []
    for acts in actions:
        o_s, r_s, d_s, term_s = [], [], [], []
        for env, a in zip(envs, acts):
            o, r, term, trunc, _ = env.step(int(a))
            done = term or trunc
            term_s.append(o)
            if done:
                o, _ = env.reset()
            o_s.append(o)
            r_s.append(r)
            d_s.append(done)
        traj.append((np.stack(o_s), np.array(r_s, dtype=np.float32), np.array(d_s), term_s))
    for e in envs:
        e.close()
    return obs0, traj


def _run_vec(vec, seed, actions):
    vec.seed(seed)
    obs0 = vec.reset()
    traj = []
    for acts in actions:
        o, r, d, infos = vec.step(acts)
        traj.append((o, r, d, infos))
    return obs0, traj


@pytest.mark.slow
def test_batched_equals_single_envs(scorer, bank_dir):
    obs0_ref, ref = _run_singles(scorer, bank_dir, 7, ACTIONS)
    vec = _vec(scorer, bank_dir, cache_size=0)
    obs0, got = _run_vec(vec, 7, ACTIONS)
    assert obs0.shape == (N, vec.observation_space.shape[0]) and obs0.dtype == np.float32
    np.testing.assert_allclose(obs0, obs0_ref, atol=1e-5, rtol=0)
    n_done = 0
    for (o_r, r_r, d_r, term_r), (o, r, d, infos) in zip(ref, got):
        assert o.dtype == np.float32 and o.shape == obs0.shape
        np.testing.assert_allclose(o, o_r, atol=1e-5, rtol=0)
        np.testing.assert_allclose(r, r_r, atol=1e-5, rtol=0)
        np.testing.assert_array_equal(d, d_r)
        for i in np.flatnonzero(d):
            n_done += 1
            assert "terminal_observation" in infos[i] and "TimeLimit.truncated" in infos[i]
            np.testing.assert_allclose(infos[i]["terminal_observation"], term_r[i], atol=1e-5, rtol=0)
            assert infos[i]["TimeLimit.truncated"] is False  # CAPTURE terminates
    assert n_done >= 6
    imgs = vec.render()
    assert imgs.shape == (N, 32, 32, 3) and imgs.dtype == np.uint8
    vec.close()


@pytest.mark.slow
def test_truncation_sets_timelimit_flag(scorer, bank_dir):
    vec = _vec(scorer, bank_dir, n=2, max_actions=3, cache_size=0)
    vec.seed(0)
    vec.reset()
    for _k in range(3):
        _, r, d, infos = vec.step(np.array([5, 6]))
    assert d.all() and np.all(r == -1.0)
    assert all(inf["TimeLimit.truncated"] is True and "terminal_observation" in inf for inf in infos)
    vec.close()


@pytest.mark.slow
def test_cache_hits_equal_fresh_computation(scorer, bank_dir):
    # turn left then right: every second view was seen before
    acts = np.array([[5, 5]] + [[6, 6], [5, 5]] * 5)
    vec = _vec(scorer, bank_dir, n=2)
    _, got = _run_vec(vec, 11, acts)
    info = vec.cache_info()
    assert info["hits"] > 0 and info["hit_rate"] > 0 and info["misses"] > 0
    assert info["hits"] + info["misses"] > 0 and 0 < info["size"] <= 50_000
    # the cached scores/features equal a fresh batch-1 computation
    for env in vec.envs:
        key = (env.scene.hash, env.pose.key, env.features)
        s, f = vec.cache.get(key)
        s_ref, f_ref = scorer.score_and_features([env.renderer.render_rgb(env.pose)], layers=env.features)
        assert abs(s - float(s_ref[0])) < 1e-5
        np.testing.assert_allclose(f, f_ref[0], atol=1e-5, rtol=0)
        assert f.dtype == np.float32
    # and the whole run equals the run with the cache disabled
    ref = _vec(scorer, bank_dir, n=2, cache_size=0)
    _, want = _run_vec(ref, 11, acts)
    assert ref.cache_info()["hits"] == 0
    for (o, r, d, _), (o_r, r_r, d_r, _) in zip(got, want):
        np.testing.assert_allclose(o, o_r, atol=1e-5, rtol=0)
        np.testing.assert_allclose(r, r_r, atol=1e-5, rtol=0)
        np.testing.assert_array_equal(d, d_r)
    # hits render lazily
    assert vec.render().shape == (2, 32, 32, 3)
    vec.close()
    ref.close()


def test_view_cache_exact_copies_and_lru():
    c = ViewCache(2)
    f = np.arange(4, dtype=np.float32)
    assert c.get("a") is None
    c.put("a", 0.5, f)
    f[0] = 99  # the cache holds its own copy
    s, g = c.get("a")
    assert s == 0.5 and np.array_equal(g, np.arange(4, dtype=np.float32)) and g.dtype == np.float32
    g[1] = 42  # a hit returns a copy
    s2, g2 = c.get("a")
    assert np.array_equal(g2, np.arange(4, dtype=np.float32))
    c.put("b", 1.0, f)
    c.put("c", 2.0, f)  # evicts the least recently used ('a')
    assert len(c) == 2 and c.get("a") is None
    assert c.hits == 2 and c.misses == 2 and c.hit_rate == 0.5
    with pytest.raises(ValueError, match="cache_size"):
        ViewCache(-1)


@pytest.mark.slow
def test_bad_input(scorer, bank_dir):
    for bad in (0, -2, 1.5, True):
        with pytest.raises(ValueError, match="n_envs"):
            BatchedAutoPhotoVecEnv(bad, **_kw(scorer, bank_dir))
    vec = _vec(scorer, bank_dir, n=2)
    vec.reset()
    with pytest.raises(ValueError, match="expected 2 actions"):
        vec.step(np.array([0, 1, 2]))
    with pytest.raises(ValueError, match="expected 2 actions"):
        vec.step(np.array(0))
    with pytest.raises(ValueError, match="environment 1: invalid action 11"):
        vec.step(np.array([0, 11]))
    small = _vec(scorer, bank_dir, n=2, n_actions=5)
    small.reset()
    with pytest.raises(ValueError, match="outside"):
        small.step(np.array([7, 0]))
    small.close()
    assert vec.get_attr("size") == [32, 32] and vec.env_method("render", indices=0)[0] is not None
    vec.set_attr("progress", False)
    import gymnasium as gym

    assert vec.env_is_wrapped(gym.Wrapper) == [False, False]
    vec.close()


@pytest.mark.slow
def test_recurrent_ppo_accepts_it(scorer, bank_dir):
    from sb3_contrib import RecurrentPPO

    vec = _vec(scorer, bank_dir, n=2)
    model = RecurrentPPO("MlpLstmPolicy", vec, n_steps=8, batch_size=16, n_epochs=1, seed=0, device="cpu")
    model.learn(16)
    assert model.num_timesteps >= 16
    vec.close()


@pytest.mark.slow
def test_bench_env_cli_runs(scorer, bank_dir, capsys, monkeypatch):
    from autophoto import cli

    monkeypatch.setattr("autophoto.env.photo_env.default_scorer", lambda: scorer)
    rc = cli.main(["bench", "env", "--n-envs", "2", "--steps", "3", "--size", "32", "--bank-size", "60",
                   "--n-scenes", "1", "--bank-cache", str(bank_dir)])
    out = capsys.readouterr().out
    assert rc == 0 and "naive" in out and "(c) batched env + pose cache" in out and "hit rate" in out
    assert "vs naive" in out and "1.0x" in out and "(d) bare batched CNN forward" in out


@pytest.mark.slow
def test_prefetch_fills_the_cache_so_peeks_hit(tmp_path):
    import torch

    from autophoto.env.vector import BatchedAutoPhotoVecEnv

    torch.manual_seed(0)
    sc = Scorer(make_model(ModelPreset("tiny", 8, 32)))
    vec = BatchedAutoPhotoVecEnv(1, scorer=sc, scenes=[("apartments", 1000)], bank_size=60, bank_cache=tmp_path,
                                 size=32, mode="eval")
    vec.reset()
    env = vec.envs[0]
    calls = vec.forward_calls
    env.prefetch([0, 1, 2, 4, 5, 6, 7, 8])
    assert vec.forward_calls == calls + 1  # one batched forward for all neighbours
    before = dict(vec.cache_info())
    peeks = [env.peek(a) for a in (0, 1, 2, 4, 5, 6, 7, 8)]
    after = vec.cache_info()
    assert vec.forward_calls == calls + 1 and after["misses"] == before["misses"]
    # a peek answers what a real step would see
    pose, phi, _ = peeks[1]
    _, _, _, _, info = env.step(1)
    assert info["pose"] == pose and info["score"] == phi
    vec.close()
