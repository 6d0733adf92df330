"""The environment soak (autophoto.env.soak): random actions on scenes of both families give no
crash, no NaN, never a camera in an obstacle or outside the walls, collisions in place; and the
soak's checks do catch a navigator that breaks those rules or a scorer that gives NaN."""

from __future__ import annotations

import os

import numpy as np
import pytest

import autophoto  # noqa: F401
from autophoto.env.soak import VIOLATIONS, format_soak, main, soak, soak_seeds
from autophoto.world.navigation import Navigator, Pose

QUICK = os.environ.get("AUTOPHOTO_QUICK") == "1"


def _clean(res):
    assert res["violations"] == dict.fromkeys(VIOLATIONS, 0), res["problems"]
    assert res["problems"] == []


@pytest.mark.slow
@pytest.mark.parametrize("family", ["apartments", "lofts"])
def test_soak_quick(scorer, family):
    res = soak(family, 2, n_actions=300, seed=0, full_actions=30, scorer=scorer, max_actions=15)
    _clean(res)
    assert res["scenes"] == 2 and res["actions"] == 600 and res["full_actions"] == 60
    # every kind of event happened: captures, truncations, collisions
    assert res["episodes"] > 20 and res["truncations"] > 0 and res["collisions"] > 0
    assert res["captures"] == res["episodes"] - res["truncations"]
    assert "violations: 0" in format_soak(res)


@pytest.mark.slow
@pytest.mark.parametrize("family", ["apartments", "lofts"])
def test_soak_longer(scorer, family):
    # quick mode: 3 scenes x 1000 actions; otherwise 10 x 2000 (docs/reliability.md has the full 10^4 x 50 x 2)
    n_scenes, n_actions = (3, 1000) if QUICK else (10, 2000)
    res = soak(family, n_scenes, n_actions=n_actions, seed=1, full_actions=50, scorer=scorer)
    _clean(res)
    assert res["actions"] == n_scenes * n_actions and res["collisions"] > 0


def test_soak_catches_a_navigator_that_walks_through_walls(scorer, monkeypatch):
    def no_collisions(self, pose, action):  # every move goes, nothing ever collides
        from autophoto.constants import ACTION_TRANSLATION_M, ACTION_YAW_DEG

        th = np.radians(pose.yaw_deg)
        d = ACTION_TRANSLATION_M[int(action)]
        return Pose(pose.x + d * np.cos(th), pose.y + d * np.sin(th), pose.yaw_deg + ACTION_YAW_DEG[int(action)]), False

    monkeypatch.setattr(Navigator, "move", no_collisions)
    res = soak("apartments", [1000], n_actions=400, full_actions=0, scorer=scorer)
    v = res["violations"]
    assert v["not_navigable"] > 0 and v["in_obstacle"] > 0 and res["collisions"] == 0
    assert res["problems"] and "not_navigable" in "".join(res["problems"])


@pytest.mark.slow
def test_soak_catches_a_collision_that_moves(scorer, monkeypatch):
    real = Navigator.move

    def sliding(self, pose, action):  # reports the collision but moves one cell anyway
        new, hit = real(self, pose, action)
        return (Pose(pose.x + 0.05, pose.y, pose.yaw_deg), True) if hit else (new, hit)

    monkeypatch.setattr(Navigator, "move", sliding)
    res = soak("lofts", [2000], n_actions=400, full_actions=0, scorer=scorer)
    assert res["violations"]["collision_moved"] == res["collisions"] > 0


@pytest.mark.slow
def test_soak_catches_nan_observations(scorer):
    class NaNFeatures:  # a scorer whose scores are fine (the view bank builds) but features are NaN
        def __init__(self, inner):
            self.inner, self.model, self.hash, self.score = inner, inner.model, inner.hash, inner.score

        def score_and_features(self, images, layers="multi"):
            s, f = self.inner.score_and_features(images, layers)
            return s, np.full_like(f, np.nan)

    res = soak("apartments", [1000], n_actions=50, full_actions=20, scorer=NaNFeatures(scorer))
    assert res["violations"]["non_finite"] >= 20


def test_soak_crash_names_the_scene_and_action(scorer, monkeypatch):
    def boom(self, pose, action):
        raise ZeroDivisionError("injected")

    monkeypatch.setattr(Navigator, "move", boom)
    with pytest.raises(RuntimeError, match=r"soak apartments/1000 action 0 .* ZeroDivisionError: injected"):
        soak("apartments", [1000], n_actions=20, full_actions=0, seed=3, scorer=scorer)


def test_soak_arguments():
    assert soak_seeds("lofts", 50) == list(range(2000, 2050))
    assert soak_seeds("apartments", [3, 5]) == [3, 5]
    with pytest.raises(ValueError, match="unknown scene family"):
        soak_seeds("castles", 2)
    with pytest.raises(ValueError, match="seeds must be >= 1"):
        soak_seeds("lofts", 0)
    with pytest.raises(ValueError, match="n_actions must be an integer >= 1"):
        soak("lofts", 1, n_actions=0)
    with pytest.raises(SystemExit):
        main(["--actions", "x"])
