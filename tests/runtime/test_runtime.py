"""The runtime (frame in, action out): Photographer on the MuJoCo body vs the env path, the held
LSTM state, the re-query rule, the frame-only baselines, the Body protocol, the fast path and
``bench decide``."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import autophoto  # noqa: F401
from autophoto.agents.baselines import movement_actions
from autophoto.constants import CAPTURE_ACTION
from autophoto.runtime import (
    Body,
    EnvBody,
    MujocoBody,
    Photographer,
    PolicyPhotographer,
    RandomPhotographer,
    ThirdsPhotographer,
    make_photographer,
    run,
)
from autophoto.world.navigation import Pose

KEY = ("apartments", 1000)
SIZE = 48  # tiny frames: the scorer resizes them to its 128 px input, in both paths alike


@pytest.fixture(scope="module")
def scene():
    from autophoto.world.scenes import make_scene

    return make_scene(*KEY)


@pytest.fixture(scope="module")
def scorer(shipped_scorer):
    return shipped_scorer


@pytest.fixture(scope="module")
def frames():
    from conftest import render_frames

    return render_frames(KEY, SIZE, 3)


def _start(scene):
    from autophoto.evaluation.protocol import start_states

    return start_states(KEY, 1, seed=0)[0]


def _wall_pose(scene) -> Pose:
    """A navigable pose from which a step forward collides."""
    from autophoto.world.navigation import Navigator

    nav = Navigator(scene)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        p = nav.sample_pose(rng)
        if nav.move(p, 0)[1]:
            return p
    raise AssertionError("no pose facing a wall found")


def _env_path_actions(agent, scorer, scene, tmp_path, seed, max_actions):
    """Today's env path: AutoPhotoEnv observations straight into PPOAgent.act."""
    from autophoto.env.photo_env import AutoPhotoEnv

    env = AutoPhotoEnv(scenes=[KEY], mode="eval", scorer=scorer, bank_cache=tmp_path, bank_size=20, size=SIZE,
                       start_states=[_start(scene)], max_actions=max_actions)
    obs, _ = env.reset()
    agent.reseed(seed)
    actions, state, start = [], None, np.ones(1, dtype=bool)
    while True:
        a, state = agent.act(obs[None], state, start)
        a = int(np.asarray(a).reshape(-1)[0])
        start = np.zeros(1, dtype=bool)
        actions.append(a)
        obs, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.close()
            return actions


@pytest.mark.slow
@pytest.mark.parametrize("fast", [False, True])
def test_photographer_on_mujoco_body_matches_env_path(agent, scorer, scene, tmp_path, fast):
    st = _start(scene)
    for seed in (0, 7):
        want = _env_path_actions(agent, scorer, scene, tmp_path, seed, max_actions=6)
        with MujocoBody(scene, pose=st["pose"], size=SIZE) as body:
            ep = run(PolicyPhotographer(agent, scorer, fast=fast), body, max_actions=6, seed=seed)
        assert ep.actions == want
        assert len(ep.collisions) == len(ep.actions) - 1
        assert ep.forced == (want[-1] != CAPTURE_ACTION)


def test_lstm_state_is_held_across_act_and_cleared_by_reset(agent, scorer, frames):
    ph = PolicyPhotographer(agent, scorer)
    assert ph.state is None and ph.start[0]
    ph.act(frames[0])
    s_a = [np.asarray(s).copy() for s in ph.state]
    assert not ph.start[0]  # the next call continues the episode
    ph.act(frames[1])
    s_ab = [np.asarray(s).copy() for s in ph.state]
    ph.reset()
    assert ph.state is None and ph.start[0]
    ph.act(frames[1])
    s_b = [np.asarray(s).copy() for s in ph.state]
    assert not np.allclose(s_ab[0], s_b[0])  # the memory of frame 0 changed the state after frame 1
    ph.reset()
    ph.act(frames[0])
    assert all(np.array_equal(x, y) for x, y in zip(s_a, ph.state))  # reset really starts afresh
    # the logits after [0, 1] differ from a fresh look at frame 1: the policy uses its memory
    obs = ph.observe(frames[1])[1]
    held = ph.logits(obs, [torch.as_tensor(s) for s in s_a], np.zeros(1, dtype=bool))
    fresh = ph.logits(obs, None, np.ones(1, dtype=bool))
    assert not torch.allclose(held, fresh)


def _photographers(agent, imitation, scorer):
    from autophoto.agents.ppo import PPOAgent

    det = PPOAgent(agent.model, deterministic=True, scorer_hash=agent.scorer_hash)
    return {"ppo": PolicyPhotographer(agent, scorer), "ppo-deterministic": PolicyPhotographer(det, scorer),
            "ppo-fast": PolicyPhotographer(agent, scorer, fast=True),
            "imitation": PolicyPhotographer(imitation, scorer), "random": RandomPhotographer(),
            "rule-of-thirds": ThirdsPhotographer()}


def _state_copy(ph):
    st = getattr(ph, "state", None)
    return None if st is None else [np.asarray(s).copy() for s in st]


@pytest.mark.slow
def test_blocked_never_returns_a_refused_action_and_keeps_the_state(agent, imitation, scorer, frames):
    for name, ph in _photographers(agent, imitation, scorer).items():
        assert isinstance(ph, Photographer), name
        with pytest.raises(RuntimeError, match="act"):
            type(ph)(*(() if name in ("random", "rule-of-thirds") else (ph.agent, scorer))).blocked(0)
        for k, f in enumerate(frames[:3]):
            ph.reset(seed=k)
            a = ph.act(f)
            before = _state_copy(ph)
            refused = []
            while a != CAPTURE_ACTION:
                refused.append(a)
                a = ph.blocked(a)
                assert a not in refused, (name, refused, a)
                after = _state_copy(ph)
                assert (before is None and after is None) or all(np.array_equal(x, y) for x, y in zip(before, after))
            assert len(refused) <= 8
            ph.reset(seed=k)
            ph.act(f)
            answers = [ph.blocked(m) for m in movement_actions(9)]
            assert all(b not in movement_actions(9)[:i + 1] for i, b in enumerate(answers)), (name, answers)
            assert answers[-1] == CAPTURE_ACTION  # with every move refused, CAPTURE
            with pytest.raises(ValueError, match="CAPTURE"):
                ph.blocked(CAPTURE_ACTION)


def test_blocked_redraws_from_the_policy(agent, scorer, frames):
    """A deterministic policy's answer to a refusal is its next best action."""
    from autophoto.agents.ppo import PPOAgent

    ph = PolicyPhotographer(PPOAgent(agent.model, deterministic=True, scorer_hash=agent.scorer_hash), scorer)
    a = ph.act(frames[0])
    obs = ph.observe(frames[0])[1]
    order = torch.argsort(ph.logits(obs, None, np.ones(1, dtype=bool)), descending=True).tolist()
    assert a == order[0]
    if a != CAPTURE_ACTION:
        assert ph.blocked(a) == order[1]


class _RefusingBody:
    """A body that refuses every forward step and accepts everything else."""

    def __init__(self, frame):
        self.f, self.moves = frame, []

    def frame(self):
        return self.f

    def move(self, action):
        self.moves.append(int(action))
        return int(action) == 0


def test_run_requeries_blocked_actions(frames):
    body = _RefusingBody(frames[0])
    assert isinstance(body, Body)
    ep = run(RandomPhotographer(budget=40, seed=1), body, on_collision="blocked")
    assert ep.n_collisions > 0 and ep.requeries == ep.n_collisions
    after = [body.moves[i + 1] for i, m in enumerate(body.moves[:-1]) if m == 0]
    assert after and 0 not in after  # a refused forward is never asked for again from the same frame
    ep2 = run(RandomPhotographer(budget=40, seed=1), _RefusingBody(frames[0]), on_collision="again")
    assert ep2.requeries == 0
    with pytest.raises(ValueError, match="on_collision"):
        run(RandomPhotographer(), body, on_collision="retry")
    with pytest.raises(ValueError, match="max_actions"):
        run(RandomPhotographer(), body, max_actions=0)


@pytest.mark.slow
def test_frame_only_baselines_through_the_same_api(scene, scorer, tmp_path):
    from autophoto.agents.baselines import RuleOfThirds
    from autophoto.agents.common import Budget
    from autophoto.env.photo_env import AutoPhotoEnv

    st = _start(scene)
    with MujocoBody(scene, pose=st["pose"], size=SIZE) as body:
        ep = run(RandomPhotographer(budget=5), body, seed=3)
    assert len(ep.actions) == 6 and ep.actions[-1] == CAPTURE_ACTION and not ep.forced
    assert len(body.trajectory) == 6
    # the Rule of Thirds photographer makes the baseline's own moves from the same start
    env = AutoPhotoEnv(scenes=[KEY], mode="eval", scorer=scorer, bank_cache=tmp_path, bank_size=20, size=SIZE,
                       start_states=[st])
    env.reset()
    RuleOfThirds().run_episode(env, Budget("moves", 16), np.random.default_rng(5))
    want = [Pose(*p) for p in env.trajectory]
    env.close()
    assert len(want) >= 3  # the baseline moved: the comparison is not the trivial capture at the start
    with MujocoBody(scene, pose=st["pose"], size=SIZE) as body:
        ep = run(make_photographer("rule-of-thirds"), body, seed=5)
        assert body.trajectory == want
    assert ep.actions[-1] == CAPTURE_ACTION and len(ep.actions) <= 17
    with pytest.raises(ValueError, match="greedy"):
        make_photographer("greedy")


def test_mujoco_body_satisfies_body_and_collides_into_a_wall(scene):
    p = _wall_pose(scene)
    with MujocoBody(scene, pose=p, size=SIZE) as body:
        assert isinstance(body, Body)
        f0 = body.frame()
        assert f0.shape == (SIZE, SIZE, 3) and f0.dtype == np.uint8
        assert body.move(0) is True
        assert body.pose == p and np.array_equal(body.frame(), f0)  # refused: it stayed put
        assert body.move(7) is False and body.pose != p  # a turn never collides
        with pytest.raises(ValueError, match="CAPTURE"):
            body.move(CAPTURE_ACTION)
    with pytest.raises(ValueError, match="not navigable"):
        MujocoBody(scene, pose=(-50.0, -50.0, 0.0), size=SIZE)


class _Forward:
    """Forward three times, then CAPTURE (the batched ``act`` API)."""

    name = "forward"

    def act(self, obs, state, episode_start):
        k = 0 if episode_start[0] else state + 1
        return np.array([0 if k < 3 else CAPTURE_ACTION]), k


def test_capture_records_collisions_through_the_env_body(scene, tmp_path):
    from autophoto.aesthetics.model import ModelPreset, Scorer, make_model
    from autophoto.env.photo_env import AutoPhotoEnv
    from autophoto.evaluation.capture import run_recorded

    torch.manual_seed(0)
    tiny = Scorer(make_model(ModelPreset("tiny", 8, 32)))
    p = _wall_pose(scene)
    env = AutoPhotoEnv(scenes=[KEY], mode="eval", scorer=tiny, bank_cache=tmp_path, bank_size=20, size=32,
                       start_states=[{"scene": KEY, "pose": p}])
    env.reset()
    assert isinstance(EnvBody(env), Body)
    rec = run_recorded(_Forward(), env)
    acts = [s["action"] for s in rec["steps"]]
    assert acts == [None, 0, 0, 0, CAPTURE_ACTION]
    assert [s["collided"] for s in rec["steps"][1:4]] == [True, True, True]
    assert rec["info"]["collisions"] == 3 and len(rec["views"]) == 4
    env.close()


@pytest.mark.slow
def test_fast_path_gives_the_reference_actions_and_scores(agent, imitation, scorer, frames):
    from autophoto.runtime.fast import SCORE_ATOL

    for ag in (agent, imitation):
        ref, fast = PolicyPhotographer(ag, scorer), PolicyPhotographer(ag, scorer, fast=True)
        for seed in range(2):  # one episode after the other: both sample from the agent's one RNG
            ref.reset(seed=seed)
            want = [(ref.act(f), ref.score) for f in frames]
            fast.reset(seed=seed)
            got = [(fast.act(f), fast.score) for f in frames]
            assert [a for a, _ in got] == [a for a, _ in want]
            assert max(abs(s - t) for (_, s), (_, t) in zip(got, want)) <= SCORE_ATOL
        s1, f1 = ref.observe(frames[0])
        s2, f2 = fast.observe(frames[0])
        assert np.abs(f1 - f2).max() <= SCORE_ATOL


def test_lean_sb3_step_is_bitwise_sb3(agent, scorer, frames):
    from autophoto.runtime.fast import sb3_step

    policy = agent.model
    obs = torch.as_tensor(scorer.score_and_features(frames[:1])[1])
    z = torch.zeros(policy.lstm_hidden_state_shape)
    state = (z, z)
    with torch.inference_mode():
        for start in (1.0, 0.0):
            dist, want_state = policy.get_distribution(obs, state, torch.tensor([start]))
            logits, got_state = sb3_step(policy, obs, None if start else state, bool(start))
            assert torch.equal(dist.distribution.logits, logits - logits.logsumexp(-1, keepdim=True))
            assert all(torch.equal(a, b) for a, b in zip(want_state, got_state))
            state = got_state


@pytest.mark.slow
def test_bench_decide_prints_a_ratio(capsys):
    from autophoto.cli import main

    assert main(["bench", "decide", "--frames", "2", "--min-time", "0.01"]) == 0
    out = capsys.readouterr().out
    assert "ratio vs today's step path" in out and "x; identical actions on these frames: yes" in out
    assert torch.get_num_threads() >= 1


def test_policy_trace_is_what_the_agent_computes(agent, imitation, scorer, frames):
    from autophoto.agents.ppo import load_agent
    from autophoto.runtime.photographer import policy_trace

    tr = policy_trace(agent, scorer, frames)
    n = len(frames)
    assert tr["probs"].shape == (n, 9) and tr["value"].shape == (n,) and tr["score"].shape == (n,)
    assert np.allclose(tr["probs"].sum(1), 1.0, atol=1e-5)
    # the same numbers through sb3-contrib's own API, state carried from frame to frame
    policy = agent.model
    obs = torch.as_tensor(scorer.score_and_features(frames)[1])
    z = torch.zeros(policy.lstm_hidden_state_shape)
    state = (z, z)
    with torch.inference_mode():
        for k in range(n):
            start = torch.tensor([1.0 if k == 0 else 0.0])
            value = policy.predict_values(obs[k:k + 1], state, start)
            dist, state = policy.get_distribution(obs[k:k + 1], state, start)
            assert np.allclose(dist.distribution.probs[0].numpy(), tr["probs"][k], atol=1e-5), k
            assert float(value[0, 0]) == pytest.approx(tr["value"][k], abs=1e-5), k
    # a deterministic agent acts on the trace's most likely action, frame after frame
    det = PolicyPhotographer(load_agent(deterministic=True), scorer)
    det.reset()
    assert [det.act(f) for f in frames] == tr["probs"].argmax(1).tolist()
    with pytest.raises(ValueError, match="needs a recurrent PPO agent"):
        policy_trace(imitation, scorer, frames)
