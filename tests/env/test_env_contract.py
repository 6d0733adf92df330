"""The Gymnasium contract of AutoPhotoEnv: no step after the episode ended or before the first
reset (ResetNeeded), nothing after close() (a clear error, close() idempotent), reset options
(a start scene and pose, unknown keys and unnavigable poses refused)."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.error import ClosedEnvironmentError, ResetNeeded

import autophoto  # noqa: F401
from autophoto.env.photo_env import AutoPhotoEnv, EnvClosedError
from autophoto.env.vector import BatchedAutoPhotoVecEnv
from autophoto.world.navigation import Pose

SCENES = [("apartments", 1000), ("apartments", 1001)]


def _env(scorer, bank_dir, **kw):
    base = dict(scenes=SCENES, scorer=scorer, bank_size=60, bank_cache=bank_dir, size=32)
    base.update(kw)
    return AutoPhotoEnv(**base)


# --- no step after the episode ended ---------------------------------------------------------
def test_capture_after_a_capture_raises_reset_needed(scorer, bank_dir):
    env = _env(scorer, bank_dir)
    env.reset(seed=1)
    *_, term, trunc, info = env.step(3)
    assert term and not trunc
    pose, t = env.pose, env.t
    # on the old main a second CAPTURE paid the capture reward again and counted a step
    with pytest.raises(ResetNeeded, match=r"ended with CAPTURE.*call reset\(\)"):
        env.step(3)
    with pytest.raises(ResetNeeded):
        env.step(0)  # a move is refused too, and changes nothing
    assert env.pose == pose and env.t == t
    env.reset()
    *_, term, _, _ = env.step(3)  # a reset starts a new episode that steps normally
    assert term
    env.close()


@pytest.mark.slow
def test_step_after_truncation_and_forced_capture_raises(scorer, bank_dir):
    tr = _env(scorer, bank_dir, max_actions=3)
    tr.reset(seed=2)
    outs = [tr.step(5) for _ in range(3)]
    assert outs[-1][3]
    with pytest.raises(ResetNeeded, match=r"truncated at 3 actions.*reset\(\)"):
        tr.step(5)
    ev = _env(scorer, bank_dir, max_actions=3, mode="eval")
    ev.reset(seed=2)
    outs = [ev.step(6) for _ in range(3)]
    assert outs[-1][2] and outs[-1][4]["forced_capture"]
    with pytest.raises(ResetNeeded, match="forced at the action limit"):
        ev.step(6)
    tr.close()
    ev.close()


def test_step_and_peek_before_the_first_reset(scorer, bank_dir):
    env = _env(scorer, bank_dir)
    with pytest.raises(ResetNeeded, match=r"call reset\(\) before step\(\)"):
        env.step(0)
    with pytest.raises(ResetNeeded, match="before peek"):
        env.peek(0)
    assert isinstance(_catch(env.step, 0), RuntimeError)  # the CLI reports RuntimeErrors as one line
    env.close()


def _catch(fn, *a):
    try:
        fn(*a)
    except Exception as e:  # noqa: BLE001 - returned for inspection
        return e
    raise AssertionError("no exception")


# --- close ------------------------------------------------------------------------------------
def test_closed_env_refuses_step_reset_peek_and_close_is_idempotent(scorer, bank_dir):
    env = _env(scorer, bank_dir)
    env.reset(seed=0)
    env.close()
    env.close()
    for call in (lambda: env.step(0), lambda: env.step(3), env.reset, lambda: env.reset(seed=1),
                 lambda: env.peek(1)):
        with pytest.raises(ClosedEnvironmentError, match="closed.*make a new"):
            call()
    assert isinstance(_catch(env.step, 0), (EnvClosedError, RuntimeError))
    never_reset = _env(scorer, bank_dir)
    never_reset.close()
    with pytest.raises(EnvClosedError):
        never_reset.reset()


def test_closed_vector_env_refuses_step_and_reset(scorer, bank_dir):
    vec = BatchedAutoPhotoVecEnv(2, scenes=SCENES, scorer=scorer, bank_size=60, bank_cache=bank_dir, size=32)
    vec.seed(0)
    vec.reset()
    vec.close()
    vec.close()
    with pytest.raises(ClosedEnvironmentError, match="closed"):
        vec.step(np.array([1, 2]))
    with pytest.raises(ClosedEnvironmentError, match="closed"):
        vec.reset()


# --- reset options ----------------------------------------------------------------------------
def test_reset_option_pose_and_scene(scorer, bank_dir):
    from autophoto.evaluation.protocol import start_states

    ref = _env(scorer, bank_dir, mode="eval", start_states=start_states(SCENES[1], 2, seed=5))
    o_ref, i_ref = ref.reset()
    st = start_states(SCENES[1], 1, seed=5)[0]
    env = _env(scorer, bank_dir, mode="eval")
    # a protocol start state is a valid options dict and gives the same episode start exactly
    o, info = env.reset(seed=0, options=st)
    assert info["scene"] == "apartments/1001" and info["start_pose"] == st["pose"] and env.pose == st["pose"]
    assert np.array_equal(o, o_ref) and info["tau"] == i_ref["tau"]
    p = st["pose"]
    for form in ((p.x, p.y, p.yaw_deg), p.to_dict(), np.array([p.x, p.y, p.yaw_deg])):
        o2, i2 = env.reset(options={"pose": form, "scene": list(SCENES[1])})
        assert i2["start_pose"] == p and np.array_equal(o2, o_ref)
    # "pose" alone: the scene a plain reset would use (here the one loaded)
    q = env.nav.sample_pose(np.random.default_rng(3))
    _, i3 = env.reset(options={"pose": q})
    assert i3["start_pose"] == q and i3["scene"] == "apartments/1001"
    # "scene" alone: a random start there
    _, i4 = env.reset(options={"scene": SCENES[0]})
    assert i4["scene"] == "apartments/1000" and env.nav.is_navigable(env.pose.x, env.pose.y)
    _, _, term, _, _ = env.step(3)  # the episode runs normally
    assert term
    env.close()
    ref.close()


def test_reset_options_override_start_states_without_consuming_one(scorer, bank_dir):
    starts = [{"scene": SCENES[0], "pose": Pose(3.0, 2.0, 0)}, (SCENES[1], (2.0, 2.0, 90))]
    env = _env(scorer, bank_dir, mode="eval", start_states=starts)
    assert env.reset()[1]["start_pose"] == Pose(3.0, 2.0, 0)
    q = env.nav.sample_pose(np.random.default_rng(1))
    assert env.reset(options={"pose": q, "scene": SCENES[0]})[1]["start_pose"] == q
    assert env.reset()[1]["start_pose"] == Pose(2.0, 2.0, 90)
    env.close()


def test_reset_rejects_unknown_options_and_bad_poses(scorer, bank_dir):
    env = _env(scorer, bank_dir)
    env.reset(seed=0, options={"scene": SCENES[0]})
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) 'start_pose'.*accepted keys are 'scene'.*'pose'"):
        env.reset(options={"start_pose": (1, 1, 0)})
    with pytest.raises(ValueError, match="must be a dict"):
        env.reset(options=[("pose", (1, 1, 0))])
    with pytest.raises(ValueError, match="not one of this env's scenes: apartments/1000, apartments/1001"):
        env.reset(options={"scene": ("lofts", 2000)})
    with pytest.raises(ValueError, match=r"must be \(family, seed\)"):
        env.reset(options={"scene": "apartments"})
    for bad in ((1.0, 2.0), ("a", 1, 0), (float("nan"), 1, 0), 5, {"x": 1}):
        with pytest.raises(ValueError, match="reset option 'pose' must be"):
            env.reset(options={"pose": bad})
    # outside the walls, and inside a piece of furniture (the centre of a footprint)
    nav = env.nav
    inside = [((x0 + x1) / 2, (y0 + y1) / 2) for x0, y0, x1, y1 in nav.obstacle_rects
              if (x1 - x0) > 0.5 and (y1 - y0) > 0.5 and not nav.is_navigable((x0 + x1) / 2, (y0 + y1) / 2)]
    assert inside
    for x, y in ((100.0, 100.0), (-5.0, 0.0), inside[0]):
        with pytest.raises(ValueError, match=r"not navigable in apartments/1000 .*obstacle.*outside the walls"):
            env.reset(options={"scene": SCENES[0], "pose": (x, y, 0)})
    # a refused reset leaves no episode to step (not the previous one's state)
    with pytest.raises(ResetNeeded, match="last reset"):
        env.step(0)
    env.close()


def test_vector_env_set_options_starts_every_env_at_the_pose(scorer, bank_dir):
    vec = BatchedAutoPhotoVecEnv(2, scenes=SCENES[:1], scorer=scorer, bank_size=60, bank_cache=bank_dir, size=32)
    vec.seed(0)
    vec.reset()
    q = vec.envs[0].nav.sample_pose(np.random.default_rng(7))
    vec.set_options({"pose": q})
    vec.reset()
    assert [e.pose for e in vec.envs] == [q, q]
    vec.close()
