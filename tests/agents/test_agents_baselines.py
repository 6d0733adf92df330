"""Heuristic baselines (paper Sec. 6.2, Table II): budgets, one CAPTURE, Greedy's local maximum,
Key Frame's return, the rule of thirds' saliency and decision, the registry."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import autophoto  # noqa: F401
from autophoto.agents import baselines as B
from autophoto.agents.common import Budget
from autophoto.constants import ACTION_TRANSLATION_M, ACTION_YAW_DEG, CAPTURE_ACTION
from autophoto.world.navigation import Pose

SCENES = [("apartments", 1000)]
NAMES = ("random", "rule-of-thirds", "rule-of-thirds-oracle", "greedy", "keyframe")


# --- a duck-typed env over an exactly invertible lattice with a known score -------------------
class FakeEnv:
    """Poses on the 5 cm / 10 degree lattice; a step moves by the displacement rounded half away
    from zero (so backward exactly undoes forward); leaving the box |x|, |y| <= half collides."""

    max_actions = 100

    def __init__(self, score, start=None, n_actions=9, half=2.0):
        start = Pose(0.0, 0.0, 0) if start is None else start
        self.score, self.half = score, half
        self.action_space = gym.spaces.Discrete(n_actions)
        self.pose, self.phi, self.t = start, float(score(start)), 0
        self.visited = [(start, self.phi)]
        self.peeks = 0

    def _move(self, pose, a):
        step = ACTION_TRANSLATION_M[a]
        if step == 0:
            return Pose(pose.x, pose.y, pose.yaw_deg + ACTION_YAW_DEG[a])
        th = math.radians(pose.yaw_deg)

        def cells(d):
            c = d / 0.05
            return math.copysign(math.floor(abs(c) + 0.5), c)

        new = Pose(pose.x + 0.05 * cells(step * math.cos(th)), pose.y + 0.05 * cells(step * math.sin(th)),
                   pose.yaw_deg)
        return pose if max(abs(new.x), abs(new.y)) > self.half else new

    def step(self, a):
        a = int(a)
        assert self.action_space.contains(a)
        self.t += 1
        if a == CAPTURE_ACTION:
            return None, 0.0, True, False, {"final_pose": self.pose, "final_score": self.phi, "steps": self.t}
        self.pose = self._move(self.pose, a)
        self.phi = float(self.score(self.pose))
        self.visited.append((self.pose, self.phi))
        return None, 0.0, False, False, {}

    def peek(self, a):
        self.peeks += 1
        new = self._move(self.pose, int(a))
        return new, float(self.score(new)), new == self.pose and ACTION_TRANSLATION_M[int(a)] != 0

    def render(self):
        return np.zeros((16, 16, 3), dtype=np.uint8)


def _ang(a, b):
    return (a - b + 180) % 360 - 180


def bowl(pose):
    """Concave in x, y and yaw, maximum 0 at (1.0, 0.0, 40 deg); position dominates yaw."""
    return -((pose.x - 1.0) ** 2 + pose.y**2) - 1e-5 * _ang(pose.yaw_deg, 40) ** 2


def bumpy(pose):
    return math.sin(3 * pose.x) * math.cos(2 * pose.y) + 0.3 * math.cos(math.radians(pose.yaw_deg - 20 * pose.x))


# --- Greedy -----------------------------------------------------------------------------------
def test_greedy_climbs_to_the_argmax_of_a_bowl():
    env = FakeEnv(bowl)
    info = B.Greedy().run_episode(env, Budget("moves", 16), np.random.default_rng(0))
    assert env.pose == Pose(1.0, 0.0, 40) and info["final_score"] == pytest.approx(0.0)
    assert info["greedy_local_max"] and info["budget_actions"] == 6 and env.t == 7
    assert info["probes"] == 8 * 7  # 6 improving rounds and the final one


@pytest.mark.parametrize("seed", range(4))
def test_greedy_stops_at_a_local_maximum(seed):
    rng = np.random.default_rng(seed)
    start = Pose(*rng.uniform(-1, 1, 2), int(rng.integers(36)) * 10)
    env = FakeEnv(bumpy, start=start)
    info = B.Greedy().run_episode(env, Budget("moves", 60), rng)
    assert info["greedy_local_max"]
    here = env.score(env.pose)
    assert all(env.score(env._move(env.pose, a)) <= here for a in B.movement_actions(9))
    scores = [s for _, s in env.visited]
    assert all(b > a for a, b in zip(scores, scores[1:], strict=False))  # strictly climbing


def test_greedy_cannot_afford_a_round_under_the_actions_rule():
    env = FakeEnv(bowl)
    info = B.Greedy().run_episode(env, Budget("actions", 16), np.random.default_rng(0))
    assert env.t == 1 and info["budget_actions"] == 0 and info["probes"] == 0 and env.pose == Pose(0, 0, 0)
    # with 17 actions one round (16) and its move fit
    env = FakeEnv(bowl)
    info = B.Greedy().run_episode(env, Budget("actions", 17), np.random.default_rng(0))
    assert env.t == 2 and info["probes"] == 8 and info["budget_actions"] == 17


def test_greedy_ties_go_to_the_lowest_action():
    env = FakeEnv(lambda p: 0.0 if p == Pose(0, 0, 0) else 1.0)  # every neighbour improves equally
    B.Greedy().run_episode(env, Budget("moves", 1), np.random.default_rng(0))
    assert env.visited[1][0] == env._move(Pose(0, 0, 0), 0)


# --- Key Frame --------------------------------------------------------------------------------
@pytest.mark.parametrize("rule", ["moves", "actions"])
@pytest.mark.parametrize("seed", range(6))
def test_keyframe_returns_to_the_best_view(rule, seed):
    env = FakeEnv(bumpy, start=Pose(1.8, 0.0, 0), half=2.0)  # next to the box's edge: some collisions
    info = B.KeyFrame().run_episode(env, Budget(rule, 16), np.random.default_rng(seed))
    best_pose, best = max(env.visited, key=lambda ps: ps[1])
    assert info["keyframe_returned"] and env.pose == info["keyframe_best_pose"]
    assert env.phi == pytest.approx(best) == pytest.approx(info["keyframe_best_score"])
    assert info["budget_actions"] <= 16 and info["probes"] == 0 and env.peeks == 0 and env.t == info["budget_actions"] + 1


def test_inverse_actions():
    assert B.INVERSE_ACTION == {0: 4, 4: 0, 1: 2, 2: 1, 5: 6, 6: 5, 7: 8, 8: 7}


# --- Rule of thirds ---------------------------------------------------------------------------
def test_spectral_residual_peaks_on_a_bright_square():
    img = np.full((64, 64, 3), 90, dtype=np.uint8)
    img[36:46, 12:22] = 230
    sal = B.spectral_residual_saliency(img)
    assert sal.shape == (64, 64) and sal.dtype == np.float32 and 0.0 <= sal.min() and sal.max() == pytest.approx(1.0)
    y, x = np.unravel_index(int(np.argmax(sal)), sal.shape)
    assert 33 <= y < 49 and 9 <= x < 25  # on the square (10 px) or within 3 px of it
    assert sal[30:52, 6:28].mean() > 3 * sal[:, 40:].mean()
    blob = B.dominant_blob(sal)
    assert blob is not None and abs(blob[0] - 16.5) < 4 and abs(blob[1] - 40.5) < 4
    assert not B.spectral_residual_saliency(np.full((32, 32, 3), 128, np.uint8)).any()  # a bare wall
    assert B.dominant_blob(np.zeros((32, 32), np.float32)) is None


def test_thirds_decision():
    w = h = 96
    for x in (32, 64):
        assert B.thirds_decision((x, 64), w, h) == CAPTURE_ACTION
        assert B.thirds_decision((x + 7, 64 - 7), w, h) == CAPTURE_ACTION  # within 1/12
    assert B.thirds_decision((48, 48), w, h) != CAPTURE_ACTION  # the centre
    assert B.thirds_decision((48, 64), w, h) == 6  # right of the left third: turn right (scene moves left)
    assert B.thirds_decision((20, 64), w, h) == 5  # left of it: turn left
    assert B.thirds_decision((75, 64), w, h) == 6
    assert B.thirds_decision((32, 55), w, h) == 0  # below the horizon, above the third: forward moves it down
    assert B.thirds_decision((32, 80), w, h) == 4  # too low: backward moves it up
    assert B.thirds_decision((32, 30), w, h) == 4  # above the horizon: back off
    assert B.thirds_decision(None, w, h) == 7 and B.thirds_decision(None, w, h, explore_left=False) == 8
    assert B.thirds_decision((32, 55), w, h, blocked={0}) == 7  # forward collided: explore
    assert B.thirds_decision(None, w, h, n_actions=5) == 1 and B.thirds_decision((48, 64), w, h, n_actions=5) == 2
    assert B.thirds_satisfied((32, 64), w, h) and not B.thirds_satisfied((48, 48), w, h)
    assert not B.thirds_satisfied(None, w, h)


def test_oracle_saliency_counts_subjects_only():
    from autophoto.world.geometry import CATEGORY_ID

    cat = np.full((8, 8), CATEGORY_ID["wall"], dtype=np.int32)
    cat[0, 0] = -1
    cat[5:7, 1:3] = CATEGORY_ID["sofa"]
    cat[0:2, 5:7] = CATEGORY_ID["rug"]
    sal = B.oracle_saliency(cat)
    assert sal[5, 1] > 0.5 and sal[0, 0] == 0 and sal[3, 3] == 0 and sal[0, 5] < B.ORACLE_MIN_INTEREST
    blob = B.dominant_blob(sal, B.ORACLE_MIN_INTEREST)
    assert blob == pytest.approx((1.5, 5.5))


# --- real environment -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def env(tmp_path_factory):
    import torch

    from autophoto.aesthetics.model import ModelPreset, Scorer, make_model
    from autophoto.env.photo_env import AutoPhotoEnv

    torch.manual_seed(0)
    scorer = Scorer(make_model(ModelPreset("tiny", 8, 32)))
    e = AutoPhotoEnv(scenes=SCENES, scorer=scorer, bank_size=60, bank_cache=tmp_path_factory.mktemp("bank"),
                     size=32, mode="eval")
    yield e
    e.close()


@pytest.mark.slow
@pytest.mark.parametrize("rule", ["moves", "actions"])
@pytest.mark.parametrize("name", NAMES)
def test_every_baseline_respects_the_budget_and_captures_once(env, name, rule):
    env.reset(seed=7)
    start = env.pose
    method = B.make_baseline(name)
    assert method.name == name
    budget = Budget(rule, 16)
    info = method.run_episode(env, budget, np.random.default_rng(3))
    assert env.t == budget.moves + 1 and info["steps"] == env.t  # exactly one CAPTURE, never charged
    assert info["budget_actions"] == budget.spent <= 16 and info["probes"] == budget.probes
    assert {"final_score", "success", "tau", "budget_rule"} <= set(info) and info["budget_rule"] == rule
    if name == "random":
        assert budget.moves == 16
    if name == "greedy":
        if rule == "actions":
            assert budget.moves == 0 and budget.probes == 0 and env.pose == start
        else:
            assert budget.probes == 8 * (budget.moves + int(info["greedy_local_max"]))
            assert info["final_score"] >= info["start_score"]
    if name == "keyframe":
        assert budget.probes == 0
        if info["keyframe_returned"]:
            assert env.pose == info["keyframe_best_pose"] and info["final_score"] >= info["start_score"]
            assert info["final_score"] == pytest.approx(info["keyframe_best_score"])
        else:  # lattice drift: a few 5 cm cells away at most
            p, q = env.pose, info["keyframe_best_pose"]
            assert p.yaw_deg == q.yaw_deg and math.hypot(p.x - q.x, p.y - q.y) <= 0.05 * 16 + 1e-9
    if name.startswith("rule-of-thirds"):
        assert info["saliency"] == ("oracle" if name.endswith("oracle") else "spectral")
        assert info["thirds_satisfied"] or budget.moves == 16


@pytest.mark.parametrize("rule", ["moves", "actions"])
@pytest.mark.parametrize("name", [n for n in NAMES if n != "rule-of-thirds-oracle"])  # oracle: needs a renderer
def test_five_action_space(name, rule):
    """The "w/o 10/90 rotations" ablation: only actions 0-4 (FakeEnv.step asserts it)."""
    env = FakeEnv(bumpy, n_actions=5)
    info = B.make_baseline(name).run_episode(env, Budget(rule, 16), np.random.default_rng(1))
    assert env.t == info["budget_actions"] - 2 * info["probes"] * (rule == "actions") + 1 <= 17
    assert info["budget_actions"] <= 16
    if name == "greedy" and rule == "moves":
        assert info["probes"] % 4 == 0 and info["probes"] > 0
    if name == "greedy" and rule == "actions":  # 4 probes (8) and a move fit in 16
        assert info["probes"] > 0


def test_registry():
    assert set(B.BASELINES) == set(NAMES)
    assert B.make_baseline("rule-of-thirds", saliency="oracle").saliency == "oracle"
    with pytest.raises(ValueError, match="known baselines: random, rule-of-thirds"):
        B.make_baseline("nope")
    with pytest.raises(ValueError, match="saliency"):
        B.RuleOfThirds(saliency="basnet")
    with pytest.raises(ValueError, match="cap"):
        B.RandomAgent().run_episode(FakeEnv(bowl), Budget("moves", 100), np.random.default_rng(0))
