"""The fast tier's own checks of the environment's rules (no 17-minute regression fixture).

Everything the env decides is made observable by hand here: a *hand-built view bank* written
into the bank cache where the env looks for it (the file :func:`bank_file` names for the scene,
the scorer's hash, N and seed 0), a fake scorer that only gives the feature width and a hash,
and a fake observer whose score of each pose the test chooses. So tau, the scores and every
comparison on them are known exactly:

* tau's K-nearest rule in two dimensions (Euclidean in x and y; yaw ignored), computed by hand;
* the 100-action cap at 99 / 100 / 101 actions, in training (truncation) and evaluation (forced
  CAPTURE), and a baseline budget that must stay below the cap;
* ties: equal distances (bank order: the stable sort), a sample exactly at the radius (inside),
  phi == tau (a failed CAPTURE), phi == the start score (not better), a start exactly at
  scene mean - std (kept, not re-drawn), Greedy's equal probes (lowest index) and a best probe
  equal to the current score (CAPTURE);
* the vector env's auto-reset observation (the next episode's first view; the terminal one in
  the info) and its cache key (scene hash, pose lattice key, feature mode);
* an evaluation checkpoint's resume: finished (scene, method) blocks are not run again.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import autophoto  # noqa: F401
from autophoto.agents.baselines import Greedy, RandomAgent
from autophoto.agents.common import Budget
from autophoto.constants import CAPTURE_ACTION, RESAMPLE_TRIES
from autophoto.env.photo_env import AutoPhotoEnv, ResetNeeded
from autophoto.env.threshold import ViewBank, bank_file, local_region, threshold
from autophoto.world.navigation import Navigator, Pose
from autophoto.world.scenes import make_scene

KEY = ("apartments", 1000)
KEY2 = ("apartments", 1001)
SIZE = 16
DIM = 4


class FakeModel:
    def feature_dim(self, layers="multi"):
        return DIM if layers == "multi" else DIM - 1


class FakeScorer:
    """A scorer of the Scorer protocol: score = mean pixel / 255, features = four channel statistics."""

    hash = "fake-scorer"
    model = FakeModel()

    def __init__(self):
        self.calls = 0

    def score(self, images):
        return np.array([float(np.mean(im)) / 255 for im in images], dtype=np.float32)

    def score_and_features(self, images, layers="multi"):
        self.calls += 1
        s = self.score(images)
        f = np.array([[np.mean(im[..., c]) for c in range(3)] + [np.std(im)] for im in images], dtype=np.float32)
        return s, (f if layers == "multi" else f[:, :DIM - 1])


class ScriptedObserver:
    """phi of a pose: ``phi(pose)`` (a function) or the next value of a list; features encode phi."""

    def __init__(self, phi):
        self.phi, self.calls = phi, 0

    def observe(self, env, pose):
        self.calls += 1
        p = self.phi(pose) if callable(self.phi) else self.phi[min(self.calls - 1, len(self.phi) - 1)]
        return float(p), np.full(DIM, p, dtype=np.float32), None

    def prefetch(self, env, poses):
        return None


@pytest.fixture(scope="module")
def scene():
    return make_scene(*KEY)


@pytest.fixture(scope="module")
def starts(scene):
    nav = Navigator(scene)
    rng = np.random.default_rng(3)
    return [nav.sample_pose(rng) for _ in range(4)]


def write_bank(folder, scene, poses, scores, scorer_hash=FakeScorer.hash):
    """A hand-made bank where the env looks for the bank of ``scene`` (N = len(scores), seed 0)."""
    bank = ViewBank(scene.name, scene.hash, scorer_hash, np.asarray(poses, float), np.asarray(scores, float))
    bank.save(bank_file(folder, scene, scorer_hash, len(bank), 0))
    return bank


def make_env(folder, n, observer=None, scenes=(KEY,), **kw):
    cfg = dict(scenes=list(scenes), bank_size=n, bank_cache=folder, size=SIZE)
    cfg.update(kw)
    return AutoPhotoEnv(observer=observer, scorer=FakeScorer(), **cfg)


def _offsets(start, offsets, yaws):
    return [(start.x + dx, start.y + dy, yaw) for (dx, dy), yaw in zip(offsets, yaws)]


# the five hand bank samples around a start: (dx, dy) and score
# Euclidean d^2: A 2, B 2.25, C 2.56, D 9.01, E 9.01; L1: B 1.5 < C 1.6 < A 2; |dx| only: C 0, E 0.1;
# |dy| only: B 0, D 0.1. With K = 2: Euclid {A, B} -> mean 3 + std 1 = 4; L1 {B, C} -> 8;
# x only {C, E} -> 32; y only {B, D} -> 16; by yaw the nearest would be other samples again.
OFFSETS = [(1.0, 1.0), (1.5, 0.0), (0.0, 1.6), (3.0, 0.1), (0.1, 3.0)]
SCORES = [2.0, 4.0, 8.0, 16.0, 32.0]
YAWS = [180, 90, 0, 10, 350]


# ------------------------------------------------------------------------------ tau, two dimensions
def test_knn_tau_is_euclidean_in_x_and_y_by_hand():
    bank = ViewBank("t/0", "h", "s", _offsets(Pose(0, 0, 0), OFFSETS, YAWS), SCORES)
    assert threshold(bank, Pose(0, 0, 0), "knn", k=2) == pytest.approx(4.0, abs=1e-12)
    # K = 3: {A, B, C} -> mean 14/3, population std sqrt(((2-14/3)^2 + (4-14/3)^2 + (8-14/3)^2) / 3)
    m = 14 / 3
    sd = math.sqrt(((2 - m) ** 2 + (4 - m) ** 2 + (8 - m) ** 2) / 3)
    assert threshold(bank, (0, 0, 123), "knn", k=3) == pytest.approx(m + sd, abs=1e-12)
    # the radius rule: within 1.5 m (d^2 <= 2.25) are A and B exactly (B on the circle counts)
    assert sorted(local_region(bank, 0.0, 0.0, "radius", r=1.5).tolist()) == [0, 1]
    assert threshold(bank, (0, 0, 0), "radius", r=1.5, min_samples=2) == pytest.approx(4.0, abs=1e-12)


def test_the_env_reads_tau_from_the_k_nearest_bank_views(tmp_path, scene, starts):
    s = starts[0]
    write_bank(tmp_path, scene, _offsets(s, OFFSETS, YAWS), SCORES)
    env = make_env(tmp_path, 5, ScriptedObserver(lambda p: 3.0), tau_k=2)
    _, info = env.reset(options={"pose": s})
    assert info["tau"] == pytest.approx(4.0, abs=1e-9)
    assert env.bank.scene_tau == pytest.approx(np.mean(SCORES) + np.std(SCORES))
    env.close()
    env = make_env(tmp_path, 5, ScriptedObserver(lambda p: 3.0), tau_k=3)
    m = 14 / 3
    _, info = env.reset(options={"pose": s})
    assert info["tau"] == pytest.approx(m + math.sqrt(((2 - m) ** 2 + (4 - m) ** 2 + (8 - m) ** 2) / 3), abs=1e-9)
    env.close()
    # the radius rule through the env: fewer than 10 samples within 1.6 m: the K-nearest fallback (K = 3)
    env = make_env(tmp_path, 5, ScriptedObserver(lambda p: 3.0), tau_rule="radius", tau_radius=1.6, tau_k=3)
    _, info = env.reset(options={"pose": s})
    assert info["tau"] == pytest.approx(m + math.sqrt(((2 - m) ** 2 + (4 - m) ** 2 + (8 - m) ** 2) / 3), abs=1e-9)
    env.close()


# ------------------------------------------------------------------------------ ties
def test_equal_distances_take_the_bank_order():
    # samples 1 and 2 both 1 m from the start; K = 2 takes sample 0 (nearest) and sample 1 (first of the tie)
    bank = ViewBank("t/0", "h", "s", [(0.5, 0, 0), (0, 1, 0), (-1, 0, 0), (5, 5, 0)], [1.0, 3.0, 100.0, 7.0])
    assert local_region(bank, 0.0, 0.0, "knn", k=2).tolist() == [0, 1]
    assert threshold(bank, (0, 0, 0), k=2) == pytest.approx(2.0 + 1.0)
    swapped = ViewBank("t/0", "h", "s", [(0.5, 0, 0), (-1, 0, 0), (0, 1, 0), (5, 5, 0)], [1.0, 100.0, 3.0, 7.0])
    assert threshold(swapped, (0, 0, 0), k=2) == pytest.approx(50.5 + 49.5)


def test_capture_at_phi_equal_to_tau_fails_and_equal_to_the_start_is_not_better(tmp_path, scene, starts):
    s = starts[1]
    # both nearest samples score 0.5: tau = 0.5 + 0 exactly; the two far ones make the scene tau 1.0 + 1.0
    write_bank(tmp_path, scene, _offsets(s, [(0.1, 0), (0, 0.1), (5, 5), (6, 6)], [0] * 4), [0.5, 0.5, 1.5, 2.0])
    phis = {"v": 0.5}
    env = make_env(tmp_path, 4, ScriptedObserver(lambda p: phis["v"]), tau_k=2, mode="eval")
    _, info = env.reset(options={"pose": s})
    assert info["tau"] == 0.5 and info["start_score"] == 0.5
    _, r, term, _, info = env.step(CAPTURE_ACTION)
    assert term and r == -1.0 and info["success"] is False and info["better_than_init"] is False
    phis["v"] = 0.5 + 1e-9  # a hair above tau: a success
    env.reset(options={"pose": s})
    _, r, _, _, info = env.step(CAPTURE_ACTION)
    assert r == 1.0 and info["success"] is True and info["better_than_init"] is False  # the start itself
    # a move to a view scoring more than the start: better; scene tau = mean 1.125 + std, strictly
    scene_tau = np.mean([0.5, 0.5, 1.5, 2.0]) + np.std([0.5, 0.5, 1.5, 2.0])
    phis["v"] = 0.4
    env.reset(options={"pose": s})
    phis["v"] = float(scene_tau)
    env.step(5)
    _, r, _, _, info = env.step(CAPTURE_ACTION)
    assert info["better_than_init"] is True and info["success"] is True and info["success_scene"] is False
    env.close()


def test_a_start_exactly_at_scene_mean_minus_std_is_kept_and_one_below_is_redrawn(tmp_path, scene, starts):
    s = starts[2]
    write_bank(tmp_path, scene, _offsets(s, [(0, 0), (1, 0), (0, 1), (1, 1)], [0] * 4), [0.0, 2.0, 0.0, 2.0])
    # scene mean 1, population std 1: training re-draws starts scoring below 0
    at = ScriptedObserver([0.0, 5.0])
    env = make_env(tmp_path, 4, at, tau_k=2)
    env.reset(seed=0)
    assert at.calls == 1 and env.phi == 0.0  # kept at the first draw
    env.close()
    below = ScriptedObserver([-1e-9] * RESAMPLE_TRIES + [5.0])
    env = make_env(tmp_path, 4, below, tau_k=2)
    env.reset(seed=0)
    assert below.calls == RESAMPLE_TRIES  # every try re-drawn, the last one kept
    env.close()
    ev = ScriptedObserver([-1.0, 5.0])
    env = make_env(tmp_path, 4, ev, tau_k=2, mode="eval")
    env.reset(seed=0)
    assert ev.calls == 1 and env.phi == -1.0  # evaluation never re-draws
    env.close()


class _ProbeEnv:
    """What Greedy sees of an env: the score of each action's neighbour (``peek``), moves
    (``step``) that take the probed score; ``max_actions`` for the budget check."""

    def __init__(self, phi, probes, max_actions=100):
        self.phi, self.probes, self.max_actions, self.pose = float(phi), probes, max_actions, Pose(0, 0, 0)
        self.action_space = type("S", (), {"n": 9})()
        self.taken = []

    def peek(self, a):
        return self.pose, self.probes[len(self.taken)][a], False

    def step(self, a):
        self.taken.append(int(a))
        if a == CAPTURE_ACTION:
            return None, 0.0, True, False, {"final_score": self.phi}
        self.phi = self.probes[len(self.taken) - 1][a]
        self.pose = Pose(len(self.taken) * 0.25, 0, 0)
        return None, 0.0, False, False, {}


def test_greedy_ties_lowest_index_and_needs_a_strict_improvement():
    # round 1: actions 2 and 5 tie at the best 0.9 -> action 2; round 2: the best probe equals phi -> CAPTURE
    r1 = {a: 0.1 for a in range(9)} | {2: 0.9, 5: 0.9}
    r2 = {a: 0.2 for a in range(9)} | {7: 0.9}
    env = _ProbeEnv(0.5, [r1, r2])
    info = Greedy().run_episode(env, Budget("moves", 16), np.random.default_rng(0))
    assert env.taken == [2, CAPTURE_ACTION] and info["greedy_local_max"] is True


def test_a_baseline_budget_must_stay_below_the_100_action_cap():
    env = _ProbeEnv(0.5, [{a: 0.0 for a in range(9)}] * 200)
    info = RandomAgent().run_episode(env, Budget("moves", 99), np.random.default_rng(0))
    assert len(env.taken) == 100 and env.taken[-1] == CAPTURE_ACTION and info["budget_actions"] == 99
    for limit in (100, 101):
        with pytest.raises(ValueError, match="below the env's cap of 100"):
            RandomAgent().run_episode(_ProbeEnv(0.5, []), Budget("moves", limit), np.random.default_rng(0))


# ------------------------------------------------------------------------------ the cap of 100
@pytest.fixture(scope="module")
def cap_bank(tmp_path_factory, scene, starts):
    d = tmp_path_factory.mktemp("cap")
    write_bank(d, scene, _offsets(starts[3], [(0, 0), (1, 0), (0, 1)], [0] * 3), [0.0, 1.0, 2.0])
    return d


@pytest.mark.parametrize("cap", [99, 100, 101])
def test_training_truncates_at_exactly_the_cap(cap_bank, starts, cap):
    kw = {} if cap == 100 else {"max_actions": cap}  # 100: the default
    env = make_env(cap_bank, 3, ScriptedObserver(lambda p: 0.5), tau_k=2, **kw)
    env.reset(options={"pose": starts[3]})
    outs = [env.step(5) for _ in range(cap)]  # left 10: never collides
    assert [o[3] for o in outs] == [False] * (cap - 1) + [True] and not any(o[2] for o in outs)
    assert outs[-1][1] == -1.0 and outs[-2][1] != -1.0 and outs[-1][4]["steps"] == cap
    with pytest.raises(ResetNeeded, match=f"truncated at {cap} actions"):
        env.step(5)
    env.close()


@pytest.mark.parametrize("cap", [99, 100, 101])
def test_evaluation_forces_capture_at_exactly_the_cap(cap_bank, starts, cap):
    kw = {} if cap == 100 else {"max_actions": cap}
    env = make_env(cap_bank, 3, ScriptedObserver(lambda p: 0.5), tau_k=2, mode="eval", **kw)
    _, info = env.reset(options={"pose": starts[3]})
    assert info["tau"] == pytest.approx(0.5 + 0.5)  # the two nearest: scores 0 and 1
    outs = [env.step(5) for _ in range(cap)]
    assert [o[2] for o in outs] == [False] * (cap - 1) + [True] and not any(o[3] for o in outs)
    last = outs[-1][4]
    assert last["forced_capture"] is True and last["steps"] == cap and outs[-1][1] == -1.0  # 0.5 <= tau
    assert last["final_pose"] == outs[-2][4]["pose"]  # the forced CAPTURE does not move
    # CAPTURE chosen at the cap itself is not "forced"
    env.reset(options={"pose": starts[3]})
    for _ in range(cap - 1):
        env.step(5)
    _, _, term, _, info = env.step(CAPTURE_ACTION)
    assert term and info["forced_capture"] is False and info["steps"] == cap
    env.close()


# ------------------------------------------------------------------------------ the vector env
@pytest.fixture(scope="module")
def vec_bank(tmp_path_factory, scene, starts):
    d = tmp_path_factory.mktemp("vec")
    write_bank(d, scene, _offsets(starts[0], [(0, 0), (1, 0), (0, 1)], [0] * 3), [0.0, 1.0, 2.0])
    return d


def _features_of(env, pose):
    """What the fake scorer gives for ``pose`` rendered by ``env``'s renderer (independent of the cache)."""
    _, f = FakeScorer().score_and_features([env.renderer.render_rgb(pose)])
    return f[0]


def test_vector_env_auto_reset_returns_the_next_episodes_first_view(vec_bank, starts):
    from autophoto.env.vector import BatchedAutoPhotoVecEnv

    scorer = FakeScorer()
    vec = BatchedAutoPhotoVecEnv(2, scorer=scorer, scenes=[KEY], bank_size=3, bank_cache=vec_bank, size=SIZE, tau_k=2)
    s0, s1, s2 = (Pose(*p) for p in starts[:3])
    vec.env_method("set_start_states", [(KEY, s0), (KEY, s2)], indices=[0])
    vec.env_method("set_start_states", [(KEY, s2), (KEY, s1)], indices=[1])
    obs = vec.reset()
    e0, e1 = vec.envs
    assert e0.pose == s0 and e1.pose == s2
    np.testing.assert_allclose(obs[0], _features_of(e0, s0), atol=1e-6)
    first = obs[0].copy()
    calls, hits = scorer.calls, vec.cache_info()["hits"]
    obs, rews, dones, infos = vec.step(np.array([CAPTURE_ACTION, 5]))
    assert dones.tolist() == [True, False]
    # env 0: the terminal observation is the captured view's; the returned one is the next start's (s2)
    np.testing.assert_array_equal(infos[0]["terminal_observation"], first)
    assert infos[0]["TimeLimit.truncated"] is False and infos[0]["final_pose"] == s0
    assert e0.pose == s2 and vec.reset_infos[0]["start_pose"] == s2
    np.testing.assert_allclose(obs[0], _features_of(e0, s2), atol=1e-6)
    np.testing.assert_array_equal(obs[0], e0.obs)
    # s2 in this scene and feature mode was scored at env 1's reset: the cache answers env 0's reset
    assert vec.cache_info()["hits"] == hits + 1 and scorer.calls == calls + 1  # one forward: env 1's move
    np.testing.assert_allclose(obs[1], _features_of(e1, e1.pose), atol=1e-6)
    assert rews[1] == pytest.approx(e1.phi - float(np.mean(e1.renderer.render_rgb(s2))) / 255 + 0.1 * 0.9999**0,
                                    abs=1e-6)
    vec.close()


def test_view_cache_key_is_scene_hash_pose_lattice_key_and_feature_mode():
    from autophoto.env.vector import BatchedObserver, ViewCache

    class Renderer:
        def __init__(self):
            self.n = 0

        def render_rgb(self, pose):
            self.n += 1
            return np.full((4, 4, 3), int(10 * pose.x + pose.yaw_deg) % 255, np.uint8)

    class Env:
        def __init__(self, scene_hash, features="multi"):
            self.scene = type("Sc", (), {"hash": scene_hash})()
            self.features, self.renderer = features, Renderer()

    obs = BatchedObserver(FakeScorer(), ViewCache(10))
    a, b, other, last = Env("h1"), Env("h1"), Env("h2"), Env("h1", "last")
    p = Pose(1.0, 2.0, 30)
    phi, f, rgb = obs.observe(a, p)
    assert rgb is not None and a.renderer.n == 1
    hit = obs.observe(b, Pose(1.01, 2.0, 30))  # the same 5 cm cell and heading, another env of the scene
    assert hit[2] is None and b.renderer.n == 0 and hit[0] == phi
    np.testing.assert_array_equal(hit[1], f)
    hit[1][:] = -1  # a hit hands out a copy
    np.testing.assert_array_equal(obs.observe(b, p)[1], f)
    for env, pose in ((other, p), (last, p), (b, Pose(1.0, 2.0, 40)), (b, Pose(1.1, 2.0, 30))):
        n = env.renderer.n
        assert obs.observe(env, pose)[2] is not None and env.renderer.n == n + 1, (env.scene.hash, env.features, pose)
    assert obs.observe(last, p)[1].shape == (DIM - 1,)
    assert obs.cache.info()["hits"] == 3 and obs.cache.info()["misses"] == 5


# ------------------------------------------------------------------------------ resume
class _CountingCapture:
    """A method that captures at once and counts its episodes."""

    def __init__(self):
        self.calls = 0

    def run_episode(self, env, budget, rng):
        from autophoto.agents import common

        self.calls += 1
        return common.capture(env, budget)


def test_evaluation_resume_skips_the_finished_blocks(tmp_path):
    from autophoto.evaluation import protocol as P

    scorer = FakeScorer()
    kw = dict(config=P.eval_config([KEY, KEY2], bank_size=6, size=SIZE, episodes_per_scene=2, n_envs=1),
              scorer=scorer, bank_cache=tmp_path / "banks", progress=False)
    ck = tmp_path / "ck.json"
    a, b = _CountingCapture(), _CountingCapture()
    full = P.evaluate({"a": a, "b": b}, checkpoint=ck, **kw)
    assert (a.calls, b.calls) == (4, 4)
    saved = json.loads(ck.read_text())
    assert sorted(map(tuple, saved["completed"])) == [(f"{f}/{s}", m) for f, s in (KEY, KEY2) for m in "ab"]
    a2, b2 = _CountingCapture(), _CountingCapture()
    again = P.evaluate({"a": a2, "b": b2}, checkpoint=ck, **kw)
    assert (a2.calls, b2.calls) == (0, 0)  # everything was finished
    assert P.dumps_results(again) == P.dumps_results(full)
    # the second scene's block of b lost: only that block runs again (its two episodes)
    saved["completed"] = [c for c in saved["completed"] if c != ["apartments/1001", "b"]]
    saved["episodes"]["b"] = [r for r in saved["episodes"]["b"] if r["scene"] != "apartments/1001"]
    ck.write_text(json.dumps(saved))
    a3, b3 = _CountingCapture(), _CountingCapture()
    third = P.evaluate({"a": a3, "b": b3}, checkpoint=ck, **kw)
    assert (a3.calls, b3.calls) == (0, 2)
    assert P.dumps_results(third) == P.dumps_results(full)
