"""Tests of autophoto.world.render: view contents, camera geometry (90 degree horizontal
field of view, 1.5 m height), determinism, exposure, several renderers per process and
rendering in child processes."""

from __future__ import annotations

import hashlib
import math
import multiprocessing
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from autophoto.constants import CAMERA_HEIGHT_M
from autophoto.world import CATEGORY_ID
from autophoto.world.navigation import Pose
from autophoto.world.render import Renderer, RenderError, View, fovy_for, mp_context

APARTMENT_KEYS = (("apartments", 3), ("apartments", 1000))
LOFT_KEY = ("lofts", 2000)
WORLD_KEYS = APARTMENT_KEYS + (LOFT_KEY,)
REPO = Path(__file__).resolve().parents[2]
SIZES = ((64, 48), (96, 96))
CHILD_TIMEOUT_S = 240


def _poses(world_navigator, key, n, seed=0):
    rng = np.random.default_rng(seed)
    nav = world_navigator(*key)
    return [nav.sample_pose(rng) for _ in range(n)]


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def render_in_child(family, seed, pose, width, height):
    """Runs in a child process: render one view, return (mean, digest) of its RGB."""
    from autophoto.world import make_scene

    with Renderer(make_scene(family, seed), width, height) as r:
        rgb = r.render_rgb(pose)
    return float(rgb.mean()), _digest(rgb)


# ------------------------------------------------------------------------- contents
@pytest.mark.slow
@pytest.mark.parametrize("key", WORLD_KEYS)
@pytest.mark.parametrize("size", SIZES)
def test_view_arrays(world_scene, world_navigator, world_renderer, key, size):
    scene = world_scene(*key)
    W, H = size
    r = world_renderer(*key, W, H)
    n_obj = len(scene.objects)
    meta_ids = {o["id"] for o in scene.metadata()["objects"]}
    for pose in _poses(world_navigator, key, 3):
        v = r.render(pose, depth=True, segmentation=True)
        assert isinstance(v, View) and v.shape == (H, W) and v.pose == pose
        assert v.rgb.dtype == np.uint8 and v.rgb.shape == (H, W, 3)
        assert v.depth.dtype == np.float32 and v.depth.shape == (H, W)
        assert np.isfinite(v.depth).all()
        assert v.depth.min() > 0 and v.depth.max() < 25.0
        for a in (v.object_id, v.category_id):
            assert a.dtype == np.int32 and a.shape == (H, W)
        assert v.object_id.min() >= -1 and v.object_id.max() < n_obj
        assert v.category_id.min() >= -1 and v.category_id.max() < len(scene.metadata()["categories"])
        hit = v.object_id >= 0
        assert hit.mean() > 0.95  # a closed home: (almost) every pixel sees something
        assert np.array_equal(v.category_id[hit], scene.object_category_id[v.object_id[hit]])
        assert (v.category_id[~hit] == -1).all()
        assert set(np.unique(v.object_id[hit]).tolist()) <= meta_ids
        assert v.rgb.std() > 1.0  # not a blank frame


def test_render_flags_skip_depth_and_segmentation(world_renderer, world_navigator):
    key = APARTMENT_KEYS[0]
    r = world_renderer(*key, 64, 48)
    pose = _poses(world_navigator, key, 1, seed=5)[0]
    v = r.render(pose, depth=False, segmentation=False)
    assert v.depth is None and v.object_id is None and v.category_id is None
    assert np.array_equal(v.rgb, r.render(pose).rgb)


def _backproject(v: View, pose, width, height):
    """World coordinates of every pixel from the depth map, for hfov 90 and fovy_for."""
    d = v.depth.astype(np.float64)
    u = (np.arange(width) + 0.5) / width * 2 - 1  # -1 left edge .. +1 right edge
    w = 1 - (np.arange(height) + 0.5) / height * 2  # +1 top .. -1 bottom
    tx = math.tan(math.radians(45.0))
    ty = math.tan(math.radians(fovy_for(width, height) / 2))
    right_off = u[None, :] * tx * d
    up_off = w[:, None] * ty * d
    th = math.radians(pose.yaw_deg)
    fx, fy = math.cos(th), math.sin(th)  # forward
    rx, ry = math.sin(th), -math.cos(th)  # right
    return pose.x + fx * d + rx * right_off, pose.y + fy * d + ry * right_off, CAMERA_HEIGHT_M + up_off


@pytest.mark.slow
@pytest.mark.parametrize("key", WORLD_KEYS)
@pytest.mark.parametrize("size", SIZES + ((48, 96),))
def test_camera_geometry_backprojects_onto_floor_ceiling_and_walls(world_scene, world_navigator, world_renderer,
                                                                    key, size):
    # Depth is along the optical axis; with hfov 90 and fovy = fovy_for(W, H) every floor
    # pixel must back-project to z = 0, every ceiling pixel to z = height and every wall pixel
    # onto a wall (within the wall's half thickness + skirting).
    scene = world_scene(*key)
    W, H = size
    r = world_renderer(*key, W, H)
    walls = scene.plan.walls
    n_floor = n_ceiling = n_wall = 0
    for pose in _poses(world_navigator, key, 4, seed=11):
        v = r.render(pose)
        x, y, z = _backproject(v, pose, W, H)
        cat = v.category_id
        floor, ceiling, wall = (cat == CATEGORY_ID[c] for c in ("floor", "ceiling", "wall"))
        if floor.any():
            assert np.abs(z[floor]).max() < 0.01, pose
        if ceiling.any():
            assert np.abs(z[ceiling] - scene.height).max() < 0.01, pose
        if wall.any():
            dist = np.full(x.shape, np.inf)
            for wl in walls:
                if wl.axis == "x":
                    along = np.clip(x, wl.a - 0.05, wl.b + 0.05)
                    dist = np.minimum(dist, np.hypot(x - along, y - wl.coord))
                else:
                    along = np.clip(y, wl.a - 0.05, wl.b + 0.05)
                    dist = np.minimum(dist, np.hypot(y - along, x - wl.coord))
            assert np.percentile(dist[wall], 99) < 0.075, pose
            assert (z[wall] > -0.01).all() and (z[wall] < scene.height + 0.01).all()
        n_floor, n_ceiling, n_wall = n_floor + floor.sum(), n_ceiling + ceiling.sum(), n_wall + wall.sum()
    assert n_floor > 0 and n_ceiling > 0 and n_wall > 0


def test_fovy_for():
    assert fovy_for(128, 128) == pytest.approx(90.0, abs=1e-9)
    assert fovy_for(160, 120) == pytest.approx(math.degrees(2 * math.atan(0.75)), abs=1e-9)
    assert fovy_for(160, 120) == pytest.approx(73.7398, abs=1e-4)
    assert fovy_for(120, 240) == pytest.approx(math.degrees(2 * math.atan(2.0)), abs=1e-9)
    assert fovy_for(100, 50, hfov_deg=60) == pytest.approx(math.degrees(2 * math.atan(math.tan(math.pi / 6) / 2)))


def test_model_fovy_follows_the_aspect(world_renderer):
    r = world_renderer(*APARTMENT_KEYS[0], 64, 48)
    assert r.model.vis.global_.fovy == pytest.approx(fovy_for(64, 48))
    assert r.model.vis.global_.fovy == pytest.approx(2 * math.degrees(math.atan(0.75)))


def test_facing_a_wall_at_close_range(world_scene, world_renderer, wall_spots):
    key = APARTMENT_KEYS[0]
    scene = world_scene(*key)
    spots = wall_spots(scene, 0.4)
    assert len(spots) >= 4
    r = world_renderer(*key, 96, 96)
    for pose, dist, room, side in spots[:: max(1, len(spots) // 6)]:
        assert 0.3 <= dist <= 0.5
        v = r.render(pose)
        c = v.depth[32:64, 32:64]
        assert float(np.median(c)) == pytest.approx(dist, abs=0.01), (room, side, pose)
        assert (v.category_id[32:64, 32:64] == CATEGORY_ID["wall"]).all(), (room, side, pose)


def test_vertical_field_of_view_from_the_ceiling_line(world_scene, world_renderer, wall_spots):
    # Facing a bare wall from ~1 m in a portrait image (fovy = 2 atan 2): the ceiling shows
    # in the centre column exactly where the ray elevation exceeds (height - 1.5) / distance.
    key = APARTMENT_KEYS[1]
    scene = world_scene(*key)
    W, H = 48, 96
    r = world_renderer(*key, W, H)
    spots = wall_spots(scene, 1.0, half_width=0.3)
    assert spots
    ty = math.tan(math.radians(fovy_for(W, H) / 2))
    for pose, dist, room, side in spots[:: max(1, len(spots) // 4)]:
        v = r.render(pose)
        col = v.category_id[:, W // 2]
        tan_rows = (1 - (np.arange(H) + 0.5) / H * 2) * ty
        expected = int((tan_rows > (scene.height - CAMERA_HEIGHT_M) / dist).sum())
        got = int((col == CATEGORY_ID["ceiling"]).sum())
        assert expected > 0
        assert abs(got - expected) <= 1, (room, side, pose, got, expected)
        assert (col[:got] == CATEGORY_ID["ceiling"]).all()


# ------------------------------------------------------------------- determinism, exposure
def test_same_pose_renders_byte_identical(world_renderer, world_navigator):
    key = LOFT_KEY
    r = world_renderer(*key, 64, 48)
    pose = _poses(world_navigator, key, 1, seed=3)[0]
    a = r.render(pose)
    r.render(Pose(pose.x, pose.y, pose.yaw_deg + 90))  # something else in between
    b = r.render(pose)
    for name in ("rgb", "depth", "object_id", "category_id"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(r.render((pose.x, pose.y, pose.yaw_deg)).rgb, a.rgb)  # a plain triple


def test_render_rgb_equals_render(world_renderer, world_navigator):
    key = APARTMENT_KEYS[1]
    r = world_renderer(*key, 96, 96)
    for pose in _poses(world_navigator, key, 2, seed=4):
        rgb = r.render_rgb(pose)
        assert rgb.dtype == np.uint8 and rgb.shape == (96, 96, 3)
        assert np.array_equal(rgb, r.render(pose).rgb)
        assert np.array_equal(r.render_rgb(pose, exposure=1.7), r.render(pose, exposure=1.7).rgb)


def test_exposure(world_scene, world_renderer, world_navigator):
    key = APARTMENT_KEYS[0]
    r = world_renderer(*key, 64, 48)
    pose = _poses(world_navigator, key, 1, seed=8)[0]
    base = r.render_rgb(pose).astype(np.float64)
    bright = r.render_rgb(pose, exposure=2.0).astype(np.float64)
    dark = r.render_rgb(pose, exposure=0.5).astype(np.float64)
    assert bright.mean() > base.mean() > dark.mean()
    assert np.allclose(bright, np.clip(base * 2.0, 0, 255), atol=1.0)
    assert np.allclose(dark, base * 0.5, atol=1.0)
    v = r.render(pose, exposure=2.0)
    assert v.exposure == 2.0 and np.array_equal(v.rgb, bright.astype(np.uint8))
    for gain in (0.0, -1.0):
        with pytest.raises(ValueError, match="exposure"):
            r.render_rgb(pose, exposure=gain)
        with pytest.raises(ValueError, match="exposure"):
            r.render(pose, exposure=gain)
        with pytest.raises(ValueError, match="exposure"):
            Renderer(world_scene(*key), 64, 48, exposure=gain)
    with Renderer(world_scene(*key), 64, 48, exposure=2.0) as r2:
        assert np.array_equal(r2.render_rgb(pose), bright.astype(np.uint8))


@pytest.mark.parametrize("kw", [dict(width=0), dict(height=0), dict(width=64.0), dict(height="48"),
                                dict(width=4), dict(width=5000), dict(width=True)])
def test_renderer_rejects_bad_sizes(world_scene, kw):
    args = dict(width=64, height=48) | kw
    with pytest.raises(ValueError, match="width|height"):
        Renderer(world_scene(*APARTMENT_KEYS[0]), **args)


def test_closed_renderer_raises(world_scene):
    r = Renderer(world_scene(*APARTMENT_KEYS[0]), 32, 24)
    assert r.render_rgb((1.0, 1.0, 0)).shape == (24, 32, 3)
    r.close()
    r.close()  # idempotent
    with pytest.raises(RenderError, match="closed"):
        r.render((1.0, 1.0, 0))
    with pytest.raises(RenderError, match="closed"):
        r.render_rgb((1.0, 1.0, 0))


def test_bad_pose_raises(world_renderer):
    r = world_renderer(*APARTMENT_KEYS[0], 64, 48)
    with pytest.raises(TypeError, match="pose"):
        r.render((1.0, 2.0))


# --------------------------------------------------------------- several renderers
def test_renderers_of_different_scenes_interleave(world_renderer, world_navigator):
    ka, kb = APARTMENT_KEYS[0], LOFT_KEY
    ra, rb = world_renderer(*ka, 64, 48), world_renderer(*kb, 64, 48)
    pa = _poses(world_navigator, ka, 1, seed=21)[0]
    pb = _poses(world_navigator, kb, 1, seed=22)[0]
    a1 = ra.render(pa)
    b1 = rb.render(pb)
    a2 = ra.render(pa)
    b2 = rb.render(pb)
    for name in ("rgb", "depth", "object_id"):
        assert np.array_equal(getattr(a1, name), getattr(a2, name)), name
        assert np.array_equal(getattr(b1, name), getattr(b2, name)), name
    assert not np.array_equal(a1.rgb, b1.rgb)


def test_closing_one_renderer_leaves_the_others_working(world_scene, world_navigator):
    # "Several may coexist in one process": closing (or garbage-collecting) one renderer
    # while another one's GL context is current must not break the other one.
    ka, kb = APARTMENT_KEYS[1], LOFT_KEY
    pa = _poses(world_navigator, ka, 1, seed=31)[0]
    pb = _poses(world_navigator, kb, 1, seed=32)[0]
    ra = Renderer(world_scene(*ka), 64, 48)
    rb = Renderer(world_scene(*kb), 64, 48)
    try:
        ref_a = ra.render(pa)
        ref_b = rb.render(pb)
        ra.close()  # rb's context is the current one here
        after = rb.render(pb)
        same_rgb = np.array_equal(after.rgb, ref_b.rgb)
        same_ids = np.array_equal(after.object_id, ref_b.object_id)
        changed = float((after.object_id != ref_b.object_id).mean())
        assert same_rgb and same_ids, (f"closing renderer A broke renderer B: rgb unchanged={same_rgb}, "
                                       f"{changed:.0%} of the object ids changed")
        assert ref_a.rgb.std() > 1.0
    finally:
        ra.close()
        rb.close()


# ------------------------------------------------------------------ child processes
@pytest.mark.slow
@pytest.mark.parametrize("method", ["forkserver (mp_context)", "spawn"])
def test_rendering_in_a_child_process(world_renderer, world_navigator, method):
    key = APARTMENT_KEYS[0]
    W, H = 64, 48
    pose = _poses(world_navigator, key, 1, seed=41)[0]
    parent = world_renderer(*key, W, H).render_rgb(pose)  # the parent has a GL context
    ctx = mp_context() if method.startswith("forkserver") else multiprocessing.get_context("spawn")
    if method.startswith("forkserver"):
        assert ctx.get_start_method() == "forkserver"
    with ctx.Pool(1) as pool:
        job = pool.apply_async(render_in_child, (*key, (pose.x, pose.y, pose.yaw_deg), W, H))
        mean, digest = job.get(timeout=CHILD_TIMEOUT_S)
    assert mean == pytest.approx(float(parent.mean()), abs=1e-6)
    assert digest == _digest(parent)


_FORK_SCRIPT = textwrap.dedent("""
    import multiprocessing as mp
    import sys

    from autophoto.world import make_scene
    from autophoto.world.render import Renderer, RenderError


    def child(q):
        try:
            Renderer(make_scene("apartments", 0), 32, 24)
            q.put("no error")
        except RenderError as e:
            q.put("RenderError: " + str(e))
        except BaseException as e:
            q.put("other: " + repr(e))


    if __name__ == "__main__":
        r = Renderer(make_scene("apartments", 0), 32, 24)
        r.render_rgb((1.0, 1.0, 0))
        ctx = mp.get_context("fork")
        q = ctx.Queue()
        p = ctx.Process(target=child, args=(q,))
        p.start()
        try:
            msg = q.get(timeout=60)
        except Exception:
            msg = "HANG"
        p.join(10)
        if p.is_alive():
            p.kill()
            msg = msg + " (child still alive)"
        print("RESULT:", msg)
        sys.exit(0 if msg.startswith("RenderError") else 3)
""")


@pytest.mark.slow
def test_fork_after_gl_gives_a_clear_error(tmp_path):
    script = tmp_path / "fork_after_gl.py"
    script.write_text(_FORK_SCRIPT)
    try:
        proc = subprocess.run([sys.executable, str(script)], cwd=REPO, capture_output=True, text=True, timeout=150)
    except subprocess.TimeoutExpired:
        pytest.fail("the fork-after-GL check hung")
    out = proc.stdout + proc.stderr
    assert "RESULT: RenderError" in out, out[-2000:]
    assert "forkserver" in out.split("RESULT:", 1)[1], out[-2000:]
    assert proc.returncode == 0, out[-2000:]
