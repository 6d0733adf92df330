"""Tests of autophoto.world.navigation: the pose lattice, the nine actions, the occupancy
grid (clearance, connectivity) and free-space sampling."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autophoto.constants import (
    ACTION_NAMES,
    ACTION_TRANSLATION_M,
    ACTION_YAW_DEG,
    AGENT_RADIUS_M,
    CAPTURE_ACTION,
    N_ACTIONS,
)
from autophoto.world.navigation import ACTIONS, Navigator, Pose, check_action

APARTMENT_KEYS = (("apartments", 3), ("apartments", 1000))
LOFT_KEY = ("lofts", 2000)
WORLD_KEYS = APARTMENT_KEYS + (LOFT_KEY,)
SAMPLING_TOLERANCE_M = 0.04  # clearance of a navigable pose may fall short of the radius by this much


def _in_some_room(scene, x, y):
    return any(r.line_rect[0] <= x <= r.line_rect[2] and r.line_rect[1] <= y <= r.line_rect[3] for r in scene.rooms)


def _cell_xy(nav, i, j):
    return (i + nav.ix0) * nav.cell, (j + nav.iy0) * nav.cell


def _free_pose(nav, rng, clearance=0.6, tries=5000):
    for _ in range(tries):
        p = nav.sample_pose(rng)
        if nav.clearance_at(p.x, p.y) >= clearance:
            return p
    raise AssertionError(f"no pose with {clearance} m clearance in {nav.scene.name}")


# ----------------------------------------------------------------------------- poses
def test_pose_snaps_to_the_lattice():
    p = Pose(0.123, 0.0, 14)
    assert p.x == 0.1 and p.y == 0.0 and p.yaw_deg == 10
    assert isinstance(p.yaw_deg, int)
    q = Pose(1.0749, -2.026, 26)
    assert (q.x, q.y, q.yaw_deg) == (1.05, -2.05, 30)
    assert Pose(0.0, 0.0, -10).yaw_deg == 350
    assert Pose(0.0, 0.0, 360).yaw_deg == 0
    assert Pose(0.0, 0.0, 724).yaw_deg == 0 and Pose(0.0, 0.0, 726).yaw_deg == 10
    assert Pose(0.0, 0.0, -370).yaw_deg == 350
    assert Pose(-0.0, -0.001, 0).x == 0.0 and math.copysign(1, Pose(-0.0, -0.001, 0).y) == 1.0
    assert tuple(Pose(3, 4, 90)) == (3.0, 4.0, 90)
    assert Pose(np.float32(0.5), np.int64(1), np.float64(20)).key == Pose(0.5, 1.0, 20).key


def test_pose_keys_and_equality():
    a, b = Pose(1.0, 2.0, 30), Pose(1.004, 1.99, 31)
    assert a == b and a.key == b.key and hash(a) == hash(b)
    assert Pose(1.0, 2.0, 30) != Pose(1.05, 2.0, 30)
    assert Pose(1.0, 2.0, 30).key != Pose(1.0, 2.0, 40).key
    assert Pose(0, 0, 0).key == Pose(0, 0, 360).key == Pose(0, 0, -360).key
    assert len({Pose(0.01 * k, 0.0, 0).key for k in range(10)}) == 3  # 0, 0.05, 0.1
    assert Pose.from_dict(a.to_dict()) == a and a.to_dict() == {"x": 1.0, "y": 2.0, "yaw_deg": 30}


@pytest.mark.parametrize("bad", [(math.nan, 0, 0), (0, math.nan, 0), (0, 0, math.nan), (math.inf, 0, 0),
                                 (0, -math.inf, 0), ("1", 0, 0), (0, None, 0)])
def test_pose_rejects_non_finite(bad):
    with pytest.raises(ValueError, match="finite"):
        Pose(*bad)


# --------------------------------------------------------------------------- actions
def test_action_table():
    assert N_ACTIONS == 9 and len(ACTION_NAMES) == 9 and ACTIONS == dict(enumerate(ACTION_NAMES))
    assert ACTION_YAW_DEG == (0, 30, -30, 0, 0, 10, -10, 90, -90)
    assert ACTION_TRANSLATION_M == (0.25, 0, 0, 0, -0.25, 0, 0, 0, 0)
    assert ACTION_NAMES[CAPTURE_ACTION] == "capture"


@pytest.mark.parametrize("bad", [9, -1, 100, np.int64(9)])
def test_check_action_rejects_out_of_range(bad):
    with pytest.raises(ValueError) as e:
        check_action(bad)
    msg = str(e.value)
    for i, name in enumerate(ACTION_NAMES):
        assert f"{i} {name}" in msg, msg


@pytest.mark.parametrize("bad", [1.5, 2.0, True, False, np.bool_(True), "a", None, [1], np.array([1, 2])])
def test_check_action_rejects_non_integers(bad):
    with pytest.raises(ValueError) as e:
        check_action(bad)
    msg = str(e.value)
    assert "0..8" in msg or all(name in msg for name in ACTION_NAMES), msg


@pytest.mark.parametrize("good", [0, 3, 8, np.int64(4), np.int32(7), np.uint8(2), np.array(5)])
def test_check_action_accepts_integers(good):
    a = check_action(good)
    assert type(a) is int and a == int(good)


@pytest.mark.parametrize("key", WORLD_KEYS)
@pytest.mark.parametrize("start_yaw", [0, 30, 90, 250])
def test_move_semantics_in_free_space(world_navigator, key, start_yaw):
    nav = world_navigator(*key)
    base = _free_pose(nav, np.random.default_rng(1000 * WORLD_KEYS.index(key) + start_yaw))
    pose = Pose(base.x, base.y, start_yaw)
    assert nav.is_navigable(pose.x, pose.y)
    for a in range(N_ACTIONS):
        new, collided = nav.move(pose, a)
        assert isinstance(new, Pose)
        assert collided is False, (ACTION_NAMES[a], pose)
        assert new.yaw_deg == (pose.yaw_deg + ACTION_YAW_DEG[a]) % 360, ACTION_NAMES[a]
        step = ACTION_TRANSLATION_M[a]
        if step == 0:
            assert (new.x, new.y) == (pose.x, pose.y), ACTION_NAMES[a]
        else:
            th = math.radians(pose.yaw_deg)
            # within half a cell of the exact target on each axis
            assert abs(new.x - (pose.x + step * math.cos(th))) <= 0.025 + 1e-9, ACTION_NAMES[a]
            assert abs(new.y - (pose.y + step * math.sin(th))) <= 0.025 + 1e-9, ACTION_NAMES[a]
            # forward and backward undo each other exactly
            back, hit = nav.move(new, 4 if a == 0 else 0)
            assert not hit and back == pose
            moved = math.hypot(new.x - pose.x, new.y - pose.y)
            assert abs(moved - abs(step)) <= 0.05 * math.sqrt(0.5) + 1e-9
            # the move goes along the heading (forward) or against it (backward)
            dot = (new.x - pose.x) * math.cos(th) + (new.y - pose.y) * math.sin(th)
            assert np.sign(dot) == np.sign(step)
            assert nav.is_navigable(new.x, new.y)
    # capture changes nothing
    assert nav.move(pose, CAPTURE_ACTION) == (pose, False)
    # the actions compose: four left90 or twelve left30 come back to the start
    p = pose
    for _ in range(4):
        p, _ = nav.move(p, 7)
    assert p == pose
    for _ in range(12):
        p, _ = nav.move(p, 1)
    assert p == pose
    # forward then backward returns to the start on axis-aligned headings
    if start_yaw % 90 == 0:
        p, _ = nav.move(pose, 0)
        p, _ = nav.move(p, 4)
        assert p == pose


def test_move_accepts_triples_and_rejects_bad_actions(world_navigator):
    nav = world_navigator(*APARTMENT_KEYS[0])
    pose = _free_pose(nav, np.random.default_rng(1))
    assert nav.move((pose.x, pose.y, pose.yaw_deg), 2) == nav.move(pose, 2)
    for bad in (9, -1, 1.5, True, "a"):
        with pytest.raises(ValueError):
            nav.move(pose, bad)


@pytest.mark.parametrize("key", APARTMENT_KEYS)
def test_forward_into_a_wall_collides(world_scene, world_navigator, wall_spots, key):
    nav = world_navigator(*key)
    spots = [s for s in wall_spots(world_scene(*key), 0.4) if nav.is_navigable(s[0].x, s[0].y)]
    assert spots, key
    for pose, dist, room, side in spots[:: max(1, len(spots) // 8)]:
        new, collided = nav.move(pose, 0)
        assert collided is True and new == pose, (room, side, pose, dist)
        # the wall is what stops it: 0.25 m ahead is within the radius of the wall plane
        assert dist - 0.25 < nav.radius
        # turning on the spot is always possible
        assert nav.move(pose, 8) == (Pose(pose.x, pose.y, pose.yaw_deg - 90), False)


def test_walking_forward_ends_in_a_collision(world_navigator):
    nav = world_navigator(*LOFT_KEY)
    rng = np.random.default_rng(7)
    for _ in range(20):
        pose = nav.sample_pose(rng)
        for _ in range(200):
            new, collided = nav.move(pose, 0)
            if collided:
                assert new == pose
                break
            assert nav.is_navigable(new.x, new.y)
            pose = new
        else:
            raise AssertionError("walked 50 m without hitting anything")


# ----------------------------------------------------------------------- navigator
def test_navigator_rejects_bad_arguments(world_scene):
    scene = world_scene(*APARTMENT_KEYS[0])
    for radius in (0.0, -0.1, 1.0, 2.0):
        with pytest.raises(ValueError, match="radius"):
            Navigator(scene, radius=radius)
    with pytest.raises(ValueError, match="cell"):
        Navigator(scene, cell=0.1)
    nav = Navigator(scene)
    with pytest.raises(KeyError, match="rooms"):
        nav.room_navigable_area("no such room")


@pytest.mark.parametrize("key", WORLD_KEYS)
def test_obstacles_and_clearance(world_scene, world_navigator, key):
    scene, nav = world_scene(*key), world_navigator(*key)
    assert nav.radius == AGENT_RADIUS_M
    fps = [tuple(o.footprint) for o in scene.objects if o.footprint is not None]
    assert fps and set(fps) <= set(map(tuple, nav.obstacle_rects))
    for x0, y0, x1, y1 in nav.obstacle_rects[:: 5]:
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        assert nav.clearance_at(cx, cy) == 0.0
        assert not nav.is_navigable(cx, cy)
    # clearance_at is the exact distance to the nearest rect
    x0, y0, x1, y1 = fps[0]
    best = min(math.hypot(max(r[0] - (x1 + 0.3), 0, (x1 + 0.3) - r[2]), max(r[1] - y0, 0, y0 - r[3]))
               for r in nav.obstacle_rects)
    assert nav.clearance_at(x1 + 0.3, y0) == pytest.approx(best)
    assert nav.clearance_at(x1 + 0.3, y0) <= 0.3 + 1e-9
    # far outside the home: not navigable
    bx0, by0, bx1, by1 = scene.bounds
    assert not nav.is_navigable(bx0 - 5, by0 - 5) and not nav.is_navigable(bx1 + 1, by1 + 1)
    assert nav.room_at(bx1 + 1, by1 + 1) is None
    assert nav.navigable_area == pytest.approx(nav.navigable.sum() * 0.05**2)
    assert sum(nav.room_navigable_area(r.name) for r in scene.rooms) <= nav.navigable_area + 1e-9


@pytest.mark.parametrize("key", WORLD_KEYS)
def test_navigable_cells_keep_the_radius(world_navigator, key):
    nav = world_navigator(*key)
    rng = np.random.default_rng(0)
    nav_cells = np.argwhere(nav.navigable)
    # the boundary of the navigable region (cells with a non-navigable 4-neighbour) is
    # where a violation would show first; plus a random sample of the rest
    padded = np.pad(nav.navigable, 1, constant_values=False)
    interior = padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:]
    boundary = np.argwhere(nav.navigable & ~interior)
    assert len(boundary) > 0
    picks = np.concatenate([boundary[rng.choice(len(boundary), min(600, len(boundary)), replace=False)],
                            nav_cells[rng.choice(len(nav_cells), 300, replace=False)]])
    for j, i in picks:
        x, y = _cell_xy(nav, i, j)
        assert nav.is_navigable(x, y)
        assert nav.clearance_at(x, y) >= nav.radius - 1e-6, (x, y, nav.clearance_at(x, y))
        assert _in_some_room(nav.scene, x, y)


@pytest.mark.parametrize("key", WORLD_KEYS)
def test_sample_pose(world_scene, world_navigator, key):
    scene, nav = world_scene(*key), world_navigator(*key)
    poses = [nav.sample_pose(np.random.default_rng(123)) for _ in range(3)]
    assert poses[0] == poses[1] == poses[2]
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    seq_a = [nav.sample_pose(rng_a) for _ in range(2000)]
    seq_b = [nav.sample_pose(rng_b) for _ in range(2000)]
    assert seq_a == seq_b
    rooms = set()
    for p in seq_a:
        assert isinstance(p, Pose)
        assert nav.is_navigable(p.x, p.y)
        assert p.yaw_deg % 10 == 0 and 0 <= p.yaw_deg < 360
        assert p == Pose(p.x, p.y, p.yaw_deg)  # already on the lattice
        rooms.add(nav.room_at(p.x, p.y))
    assert rooms == {r.name for r in scene.rooms}
    assert len({p.yaw_deg for p in seq_a}) == 36
    assert len({p.key for p in seq_a}) > 1000


def _bfs(nav, start):
    seen = np.zeros_like(nav.navigable)
    seen[start] = True
    q = deque([start])
    ny, nx = nav.navigable.shape
    while q:
        j, i = q.popleft()
        for dj in (-1, 0, 1):
            for di in (-1, 0, 1):
                a, b = j + dj, i + di
                if 0 <= a < ny and 0 <= b < nx and nav.navigable[a, b] and not seen[a, b]:
                    seen[a, b] = True
                    q.append((a, b))
    return seen


@pytest.mark.parametrize("key", WORLD_KEYS)
def test_every_room_is_reachable_from_a_sampled_pose(world_scene, world_navigator, key):
    scene, nav = world_scene(*key), world_navigator(*key)
    p = nav.sample_pose(np.random.default_rng(99))
    i, j = nav.cell_of(p.x, p.y)
    seen = _bfs(nav, (j, i))
    assert np.array_equal(seen, nav.navigable)  # one connected component
    for r in scene.rooms:
        x0, y0, x1, y1 = r.rect
        i0, j0 = nav.cell_of(x0, y0)
        i1, j1 = nav.cell_of(x1, y1)
        reached = seen[j0: j1 + 1, i0: i1 + 1].sum() * nav.cell**2
        assert reached >= 1.0, (r.name, reached)


# --------------------------------------------------------------- property: random walks
@pytest.fixture(scope="module")
def walk_navigators(world_navigator):
    return {key: world_navigator(*key) for key in (APARTMENT_KEYS[0], LOFT_KEY)}


@pytest.mark.parametrize("key", [APARTMENT_KEYS[0], LOFT_KEY])
@settings(max_examples=60, deadline=None)
@given(start=st.integers(0, 2**32 - 1), actions=st.lists(st.integers(0, N_ACTIONS - 1), max_size=60))
def test_random_walks_stay_navigable(walk_navigators, key, start, actions):
    nav = walk_navigators[key]
    scene = nav.scene
    pose = nav.sample_pose(np.random.default_rng(start))
    for a in actions:
        new, collided = nav.move(pose, a)
        if collided:
            assert new == pose
        elif ACTION_TRANSLATION_M[a] == 0:
            assert (new.x, new.y) == (pose.x, pose.y)
            assert new.yaw_deg == (pose.yaw_deg + ACTION_YAW_DEG[a]) % 360
        pose = new
        assert nav.is_navigable(pose.x, pose.y), pose
        assert _in_some_room(scene, pose.x, pose.y), pose
        c = nav.clearance_at(pose.x, pose.y)
        assert c > 0, pose
        assert c >= nav.radius - SAMPLING_TOLERANCE_M, (pose, c)


@pytest.mark.parametrize("key", WORLD_KEYS)
def test_long_random_walks_stay_navigable(world_navigator, key):
    # the same invariants over long walks biased towards translation (hypothesis keeps lists short)
    nav = world_navigator(*key)
    rng = np.random.default_rng(2024)
    p_action = np.array([4, 1, 1, 0.5, 2, 1, 1, 0.5, 0.5])
    n_moved = n_collided = 0
    for _ in range(10):
        pose = nav.sample_pose(rng)
        for a in rng.choice(N_ACTIONS, size=300, p=p_action / p_action.sum()):
            new, collided = nav.move(pose, a)
            n_collided += collided
            n_moved += (new.x, new.y) != (pose.x, pose.y)
            pose = new
            assert nav.is_navigable(pose.x, pose.y), pose
            assert nav.clearance_at(pose.x, pose.y) >= nav.radius - SAMPLING_TOLERANCE_M, pose
    assert n_moved > 300 and n_collided > 10
