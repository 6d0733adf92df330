"""Tests for autophoto.viz.meshcat_viz (meshcat server is local, headless; all fast)."""

from __future__ import annotations

import base64
import math
import os
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

# import autophoto before mujoco: the package picks the headless MUJOCO_GL backend on import
from autophoto.viz import meshcat_viz as mv

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("meshcat")
cv2 = pytest.importorskip("cv2")

REPO = Path(__file__).resolve().parents[2]

XML = """
<mujoco model="viz_test">
  <asset>
    <texture name="wood" type="2d" file="t.png"/>
    <material name="floor_mat" texture="wood" texrepeat="2 2" texuniform="true"/>
    <material name="plain_tex" texture="wood" texrepeat="3 1"/>
    <material name="lamp" rgba="1 0.9 0.6 1" emission="1"/>
    <material name="glass" rgba="0.6 0.8 1 0.3"/>
    <mesh name="tet" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.1" material="floor_mat"/>
    <geom name="wall" type="box" size="2 0.05 1.2" pos="0 2 1.2" rgba="0.9 0.9 0.85 1"/>
    <geom name="ceiling" type="box" size="2 2 0.05" pos="0 0 2.5"/>
    <geom name="table" type="box" size="0.4 0.3 0.02" pos="1 0 0.7" material="plain_tex"/>
    <geom name="pole" type="cylinder" size="0.03 0.35" pos="1 0 0.35"/>
    <geom name="bottle" type="capsule" size="0.04 0.1" pos="1.2 0.1 0.85" euler="0 30 0"/>
    <geom name="bulb" type="sphere" size="0.08" pos="0 0 2.2" material="lamp"/>
    <geom name="vase" type="ellipsoid" size="0.1 0.1 0.2" pos="-1 -1 0.2" material="glass"/>
    <geom name="invisible" type="box" size=".1 .1 .1" rgba="0 0 0 0"/>
    <geom name="tetra" type="mesh" mesh="tet" pos="2 2 0"/>
    <body name="chair" pos="-1 1 0">
      <geom name="seat" type="box" size="0.2 0.2 0.02" pos="0 0 0.45"/>
    </body>
  </worldbody>
</mujoco>
"""


def _png(h: int = 16, w: int = 16) -> bytes:
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.zeros((h, w, 3), np.uint8)
    img[((yy // 4 + xx // 4) % 2) == 0] = (200, 140, 60)
    img[((yy // 4 + xx // 4) % 2) == 1] = (90, 50, 20)
    ok, buf = cv2.imencode(".png", img[:, :, ::-1])
    assert ok
    return buf.tobytes()


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(XML, assets={"t.png": _png()})


@pytest.fixture(scope="module")
def session():
    s = mv.MeshcatSession()
    yield s
    s.close()


def _gid(model, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)


def _commands(html: str) -> list[dict]:
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def _by_path(cmds, kind):
    return {c["path"]: c for c in cmds if c["type"] == kind}


def _poses(n: int = 6):
    # objects with .x/.y/.yaw_deg and plain tuples are both accepted
    out = []
    for i in range(n):
        x, y, yaw = 0.3 * i, 0.1 * i, 20.0 * i
        out.append(SimpleNamespace(x=x, y=y, yaw_deg=yaw) if i % 2 else (x, y, yaw))
    return out


# --------------------------------------------------------------------------- pure helpers


def test_frustum_geometry():
    x, y, h = 1.0, 2.0, 1.5
    for yaw, fwd in [(0.0, (1, 0, 0)), (90.0, (0, 1, 0)), (180.0, (-1, 0, 0))]:
        segs = mv._frustum_segments(x, y, yaw, h, fov_deg=90.0, depth=0.3)
        assert segs.shape == (16, 3)
        apex = np.array([x, y, h])
        np.testing.assert_allclose(segs[0], apex)  # apex at the camera
        corners = segs[1:8:2]  # far ends of the 4 apex edges
        np.testing.assert_allclose(corners.mean(axis=0), apex + 0.3 * np.array(fwd), atol=1e-9)
        # 90 deg horizontal fov, square aspect: half-width = half-height = depth
        spread = corners - corners.mean(axis=0)
        np.testing.assert_allclose(np.abs(spread[:, 2]), 0.3, atol=1e-9)
        horiz = np.linalg.norm(spread[:, :2], axis=1)
        np.testing.assert_allclose(horiz, 0.3, atol=1e-9)
    narrow = mv._frustum_segments(0, 0, 0, 1.5, fov_deg=60.0, depth=0.3)
    assert abs(narrow[1:8:2, 1]).max() == pytest.approx(0.3 * math.tan(math.radians(30)))


def test_billboard_faces_camera():
    T = mv._camera_T(1.0, 2.0, 90.0, 1.5) @ mv._billboard_local_T()
    cam = np.array([1.0, 2.0, 1.5])
    fwd = np.array([0.0, 1.0, 0.0])
    d = T[:3, 3] - cam
    assert d @ fwd > 0.3 and d[2] > 0.1  # in front of and above the camera
    assert T[:3, 0] @ fwd == pytest.approx(-1.0)  # textured +x face points back at the camera
    np.testing.assert_allclose(T[:3, 1], [0, 0, 1], atol=1e-12)  # image up is world up
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_save_html_rejects_external_urls(tmp_path):
    for bad in ('<script src="https://cdn.example.com/x.js"></script>',
                "<link rel='stylesheet' href='http://example.com/a.css'>",
                '<script type="module" src="//cdn.example.com/x.js"></script>'):
        fake = SimpleNamespace(static_html=lambda bad=bad: f"<html>{bad}</html>")
        with pytest.raises(RuntimeError):
            mv.save_html(fake, tmp_path / "bad.html")
        assert not (tmp_path / "bad.html").exists()
    ok = SimpleNamespace(static_html=lambda: '<html><script>var u="https://x";</script><a href="https://y">y</a></html>')
    out = mv.save_html(ok, tmp_path / "sub" / "ok.html")
    assert out == tmp_path / "sub" / "ok.html" and out.read_text().startswith("<html>")
    assert [p.name for p in out.parent.iterdir()] == ["ok.html"]  # no temp file left behind


def test_import_is_lazy_and_warning_free():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    # the module itself must not pull in meshcat (warns on import), mujoco, cv2 or zmq
    code = ("import sys, autophoto; before = set(sys.modules); import autophoto.viz.meshcat_viz; "
            "new = {m.split('.')[0] for m in set(sys.modules) - before}; "
            "bad = new & {'meshcat', 'mujoco', 'cv2', 'zmq', 'IPython'}; assert not bad, bad")
    r = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", code],
                       cwd=REPO, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


# --------------------------------------------------------------------------- with a server


def test_show_model_counts_and_hide(session, model):
    vis = session.vis
    n_visible = model.ngeom - 1  # the rgba-alpha-0 geom is skipped
    assert mv.show_model(vis, model) == n_visible
    ceiling = _gid(model, "ceiling")
    hidden = mv.show_model(vis, model, prefix="scene", textures=True, hide=lambda g: g == ceiling)
    assert hidden == n_visible - 1

    cmds = _commands(vis.static_html())
    objs = _by_path(cmds, "set_object")
    xfs = _by_path(cmds, "set_transform")
    # the second call replaced the first: the ceiling is gone, everything else is there
    assert f"/meshcat/scene/g{ceiling}" not in objs
    assert f"/meshcat/scene/g{_gid(model, 'invisible')}" not in objs
    for name in ("floor", "wall", "table", "pole", "bulb", "vase", "seat", "tetra"):
        assert f"/meshcat/scene/g{_gid(model, name)}" in objs, name
    cap = f"/meshcat/scene/g{_gid(model, 'bottle')}"
    assert {cap + "/cyl", cap + "/cap0", cap + "/cap1"} <= set(objs)

    def obj(name):
        return objs[f"/meshcat/scene/g{_gid(model, name)}"]["object"]

    floor = obj("floor")
    assert floor["geometries"][0]["type"] == "BoxGeometry"
    assert floor["geometries"][0]["width"] == pytest.approx(20.0)  # infinite plane -> 20 x 20 m
    assert floor["geometries"][0]["depth"] == pytest.approx(0.002)
    # textured material: PNG image, repeat scaled by the plane size (texuniform), repeat wrapping
    assert floor["materials"][0]["map"] == floor["textures"][0]["uuid"]
    assert floor["images"][0]["url"].startswith("data:image/png;base64,")
    assert floor["textures"][0]["repeat"] == pytest.approx([40.0, 40.0])
    assert floor["textures"][0]["wrap"] == [1000, 1000]
    assert obj("table")["textures"][0]["repeat"] == pytest.approx([3.0, 1.0])
    assert obj("bulb")["materials"][0]["type"] == "MeshBasicMaterial"  # emissive -> unlit
    assert obj("wall")["materials"][0]["type"] == "MeshPhongMaterial"
    wall_rgb = obj("wall")["materials"][0]["color"]
    np.testing.assert_allclose([wall_rgb >> 16, (wall_rgb >> 8) & 255, wall_rgb & 255],
                               [0.9 * 255, 0.9 * 255, 0.85 * 255], atol=1)
    vase = obj("vase")["materials"][0]
    assert vase["transparent"] is True and vase["opacity"] == pytest.approx(0.3)
    assert obj("pole")["geometries"][0]["type"] == "CylinderGeometry"
    assert obj("tetra")["geometries"][0]["type"] == "BufferGeometry"
    # meshcat cylinders run along local y: the intrinsic (column-major) matrix maps y -> z
    m = np.array(obj("pole")["object"]["matrix"]).reshape(4, 4).T
    np.testing.assert_allclose(m[:3, :3] @ [0, 1, 0], [0, 0, 1], atol=1e-12)
    # ellipsoid radii are in its intrinsic matrix
    np.testing.assert_allclose(np.diag(np.array(obj("vase")["object"]["matrix"]).reshape(4, 4))[:3],
                               [0.1, 0.1, 0.2])
    # poses are world poses: the seat sits in a body at (-1, 1, 0)
    seat_T = np.array(xfs[f"/meshcat/scene/g{_gid(model, 'seat')}"]["matrix"]).reshape(4, 4).T
    np.testing.assert_allclose(seat_T[:3, 3], [-1, 1, 0.45], atol=1e-12)
    # without textures=True no texture is uploaded
    mv.show_model(vis, model, prefix="plain")
    plain = _by_path(_commands(vis.static_html()), "set_object")
    assert "textures" not in plain[f"/meshcat/plain/g{_gid(model, 'floor')}"]["object"]
    vis["plain"].delete()


def test_show_model_uses_given_data(session, model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    data.geom_xpos[_gid(model, "seat")] = [5.0, 6.0, 7.0]
    assert mv.show_model(session.vis, model, prefix="moved", data=data) == model.ngeom - 1
    xfs = _by_path(_commands(session.vis.static_html()), "set_transform")
    T = np.array(xfs[f"/meshcat/moved/g{_gid(model, 'seat')}"]["matrix"]).reshape(4, 4).T
    np.testing.assert_allclose(T[:3, 3], [5, 6, 7])
    session.vis["moved"].delete()


def test_trajectory_animation_and_html(session, model, tmp_path):
    vis = session.vis
    mv.show_model(vis, model, textures=True)
    poses = _poses(6)
    rng = np.random.default_rng(0)
    views = [rng.integers(0, 255, size=(48, 64, 3), dtype=np.uint8) for _ in poses]
    mv.show_trajectory(vis, poses, views=views, camera_height=1.4)
    mv.animate_trajectory(vis, poses, fps=4.0, views=views)
    out = mv.save_html(vis, tmp_path / "episode.html")
    html = out.read_text(encoding="utf-8")
    assert out.stat().st_size > 100_000
    for tag in re.findall(r"<(?:script|link)\b[^>]*>", html):
        assert "http://" not in tag and "https://" not in tag, tag

    cmds = _commands(html)
    objs = _by_path(cmds, "set_object")
    assert objs["/meshcat/trajectory/path"]["object"]["object"]["type"] == "Line"
    assert objs["/meshcat/trajectory/frustums"]["object"]["object"]["type"] == "LineSegments"
    bb = objs["/meshcat/trajectory/view"]["object"]
    assert bb["images"][0]["url"].startswith("data:image/png;base64,")
    assert bb["geometries"][0]["depth"] / bb["geometries"][0]["height"] == pytest.approx(64 / 48)
    assert "/meshcat/trajectory/camera" in objs
    assert {f"/meshcat/trajectory/camera/views/v{i}" for i in range(6)} <= set(objs)

    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1
    assert anims[0]["options"]["play"] is True and anims[0]["options"]["repetitions"] == math.inf
    clips = {a["path"]: a["clip"] for a in anims[0]["animations"]}
    cam = clips["/meshcat/trajectory/camera"]
    assert cam["fps"] == 4.0
    tracks = {t["name"]: t for t in cam["tracks"]}
    pos = tracks[".position"]["keys"]
    assert [k["time"] for k in pos] == list(range(7))  # one key per pose + a final hold
    assert pos[3]["value"] == pytest.approx([0.9, 0.3, 1.5])
    assert pos[6]["value"] == pos[5]["value"]
    v2 = {k["time"]: k["value"] for k in clips["/meshcat/trajectory/camera/views/v2"]["tracks"][0]["keys"]}
    assert v2 == {0: False, 2: True, 3: False, 6: False}

    # a single view and no views are fine too; a wrong number of views is not
    mv.show_trajectory(vis, poses, views=views[-1:])
    mv.show_trajectory(vis, poses[:1])
    mv.animate_trajectory(vis, poses[:1])
    with pytest.raises(ValueError):
        mv.show_trajectory(vis, poses, views=views[:2])
    with pytest.raises(ValueError):
        mv.animate_trajectory(vis, [])


def _pid_exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover
        return True
    return True


def test_close_stops_server_and_is_idempotent():
    s = mv.MeshcatSession()
    proc = s.server_proc
    assert proc is not None and proc.poll() is None
    assert s.web_url.startswith("http://127.0.0.1:") and s.zmq_url.startswith("tcp://127.0.0.1:")
    pid = proc.pid
    s.close()
    assert proc.poll() is not None
    assert not _pid_exists(pid)
    assert not Path(f"/proc/{pid}").exists()
    s.close()  # twice is fine
    assert s.closed


def test_context_manager_closes_and_external_server_is_left_alone():
    with mv.open_visualizer() as owner:
        proc = owner.server_proc
        assert proc.poll() is None
        client = mv.MeshcatSession(zmq_url=owner.zmq_url)
        assert client.server_proc is None
        client.vis["x"].set_object(mv._line_segments(np.zeros((2, 3)), 0xFFFFFF))
        client.close()
        client.close()
        assert proc.poll() is None  # not ours to stop
        assert "/meshcat/x" in _by_path(_commands(owner.vis.static_html()), "set_object")
    assert proc.poll() is not None
    assert not _pid_exists(proc.pid)
