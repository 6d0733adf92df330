"""Meshcat visualisation of procedurally generated homes and camera trajectories.

The browser viewer (three.js) is driven through a local meshcat server, and
:func:`save_html` writes a self-contained, offline HTML snapshot of the scene
(animations included) that can be opened later without any server.

The server (:mod:`autophoto.viz._meshcat_server`, upstream meshcat's bridge
with its sockets bound explicitly) listens on 127.0.0.1 only: zmq on
tcp://127.0.0.1:6000+, the web viewer and its websocket on
http://127.0.0.1:7000+; nothing is reachable from another address of the host.
It dies with the process that started it: :meth:`MeshcatSession.close` (also
run at exit) stops it, and when the parent is killed (SIGTERM, SIGKILL, a
crash) Linux's parent-death signal, or on any platform the server's watch of
its parent pid (every 0.5 s), ends it within about a second.

Typical use::

    from autophoto.viz import meshcat_viz as mv

    with mv.open_visualizer() as session:
        vis = session.vis
        mv.show_model(vis, model, textures=True, hide=lambda g: g in ceiling_ids)
        mv.show_trajectory(vis, poses, views=[last_rgb])
        mv.animate_trajectory(vis, poses, fps=4)
        mv.save_html(vis, "out/episode.html")

Importing this module is cheap and warning-free: ``meshcat`` (whose pyzmq
ioloop import emits a DeprecationWarning), ``mujoco`` and ``cv2`` are imported
lazily inside the functions that need them.

Conventions: meshcat's world is z-up like MuJoCo's, so MuJoCo world
coordinates are used unchanged. Camera poses are planar ``(x, y, yaw_deg)``;
yaw 0 looks along +x, 90 along +y, and the camera sits at ``camera_height``.
"""

from __future__ import annotations

import atexit
import collections
import contextlib
import io
import logging
import math
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write
from ..errors import InputError, OperationError

__all__ = [
    "MeshcatSession",
    "open_visualizer",
    "show_model",
    "show_trajectory",
    "animate_trajectory",
    "save_html",
]

log = logging.getLogger(__name__)

#: Textures larger than this (in pixels, along their longer side) are
#: downscaled before upload. Every geom's ``set_object`` message carries its own
#: copy of the PNG (meshcat has no shared texture store), so this bounds the
#: size of the HTML snapshot.
MAX_TEXTURE_PX = 256
#: Billboard images (agent views) larger than this are downscaled.
MAX_VIEW_PX = 512
#: Thickness of the thin box that stands in for a MuJoCo plane (m).
PLANE_THICKNESS = 0.002
#: Full side length used for infinite MuJoCo planes (size 0) (m).
INFINITE_PLANE_EXTENT = 20.0
#: Depth of the drawn camera frustum pyramid (m).
FRUSTUM_DEPTH = 0.3
MARKER_RADIUS = 0.15  # m: the start and end spheres of a trajectory
START_COLOR, END_COLOR = 0x22CC55, 0xFFB000
#: Seconds to wait for the server to exit after SIGTERM before SIGKILL.
_TERMINATE_TIMEOUT_S = 5.0
#: Seconds to wait for a starting server to report its URLs.
_START_TIMEOUT_S = 60.0
#: Lines of the server's output kept for error messages.
_OUTPUT_TAIL_LINES = 40
#: Timeout for a reply from the meshcat server; without it a dead server would
#: hang the caller forever (zmq REQ socket).
_ZMQ_RCV_TIMEOUT_MS = 120_000

_THREE_REPEAT_WRAPPING = 1000  # THREE.RepeatWrapping


# --------------------------------------------------------------------------- #
# lazy imports
# --------------------------------------------------------------------------- #
def _meshcat():
    """Import meshcat (and its submodules) with its DeprecationWarnings silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        import meshcat.transformations
    return meshcat


def _png_bytes(img: np.ndarray) -> bytes:
    """Encode an HxW, HxWx1, HxWx3 (RGB) or HxWx4 (RGBA) uint8 array as PNG."""
    import cv2

    img = np.asarray(img)
    if img.dtype != np.uint8:
        if np.issubdtype(img.dtype, np.floating) and img.size and float(np.nanmax(img)) <= 1.0:
            img = img * 255.0
        img = np.clip(img, 0, 255).astype(np.uint8)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 3:
        if img.shape[2] == 3:
            img = img[:, :, ::-1]  # RGB -> BGR
        elif img.shape[2] == 4:
            img = img[:, :, [2, 1, 0, 3]]  # RGBA -> BGRA
        else:
            raise InputError(f"unsupported image shape {img.shape}")
    elif img.ndim != 2:
        raise InputError(f"unsupported image shape {img.shape}")
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(img))
    if not ok:  # pragma: no cover - cv2 failure
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()


def _downscale(img: np.ndarray, max_px: int) -> np.ndarray:
    h, w = img.shape[:2]
    if max(h, w) <= max_px:
        return img
    import cv2

    s = max_px / max(h, w)
    size = (max(1, round(w * s)), max(1, round(h * s)))
    return cv2.resize(img, size, interpolation=cv2.INTER_AREA)


# --------------------------------------------------------------------------- #
# session
# --------------------------------------------------------------------------- #
def _terminate_process_tree(proc: subprocess.Popen, timeout: float = _TERMINATE_TIMEOUT_S) -> None:
    """SIGTERM (then SIGKILL) ``proc`` and the rest of its own process group, and reap it.

    :func:`_start_server` (like upstream meshcat) starts the server with
    ``start_new_session=True``, so the server is the leader of its own process
    group; the group is only signalled when that is verifiably the case (never
    our own group).
    """
    pid = proc.pid
    own_group = False
    if hasattr(os, "killpg"):
        try:
            own_group = os.getpgid(pid) == pid and pid != os.getpgrp()
        except (ProcessLookupError, PermissionError):
            own_group = False

    def _signal(sig: int) -> None:
        try:
            if own_group:
                os.killpg(pid, sig)
            elif proc.poll() is None:
                proc.send_signal(sig)
        except (ProcessLookupError, PermissionError):
            pass

    if proc.poll() is None:
        _signal(signal.SIGTERM)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            _signal(signal.SIGKILL)
            proc.wait(timeout=timeout)
    # Children that outlived the leader keep the group (and thus its id) alive;
    # if the group is already gone this is a harmless ProcessLookupError.
    if own_group:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(pid, signal.SIGKILL)
    for stream in (proc.stdout, proc.stderr, proc.stdin):
        if stream is not None:
            with contextlib.suppress(Exception):
                stream.close()


def _drain(stream, tail: collections.deque, lines: queue.Queue | None) -> None:
    """Read a server pipe to its end (so the server never blocks on a full pipe), keeping its tail."""
    with contextlib.suppress(Exception):
        for raw in iter(stream.readline, b""):
            line = raw.decode("utf-8", "replace").rstrip()
            tail.append(line)
            if lines is not None:
                lines.put(line)
    if lines is not None:
        lines.put(None)  # end of output


def _server_command() -> tuple[list[str], dict[str, str]]:
    """Command line and environment of :mod:`autophoto.viz._meshcat_server` for this process."""
    # -P: the working directory is not put on the server's sys.path (no stray ./meshcat or ./autophoto)
    args = [sys.executable, "-u", "-P", "-m", "autophoto.viz._meshcat_server", "--parent-pid", str(os.getpid())]
    # Linux's death signal fires when the *thread* that started the server exits: arm it only from the
    # main thread (which lives as long as the process); the parent-pid watch covers the other cases.
    if sys.platform.startswith("linux") and threading.current_thread() is threading.main_thread():
        args.append("--death-signal")
    env = dict(os.environ)
    roots = [str(Path(__file__).resolve().parents[2])]  # autophoto and meshcat importable as here
    roots.append(str(Path(_meshcat().__file__).resolve().parents[1]))
    env["PYTHONPATH"] = os.pathsep.join(roots + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return args, env


def _read_urls(proc: subprocess.Popen, lines: queue.Queue, tail, timeout: float) -> tuple[str, str]:
    """The ``zmq_url=`` and ``web_url=`` lines a starting server prints, or RuntimeError naming its output."""
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    while len(urls) < 2:
        try:
            line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            line = "<timeout>"
        if line is None or line == "<timeout>":
            what = (f"did not report its URLs within {timeout:.0f} s" if line else
                    f"exited with code {proc.wait(timeout=_TERMINATE_TIMEOUT_S)}")
            time.sleep(0.1)  # let the stderr reader catch up
            output = "\n".join(tail) or "(no output)"
            raise OperationError(f"the meshcat server {what}; its output:\n{output}\n"
                                 "Check that meshcat is installed (pip install meshcat) and that ports "
                                 "6000+ and 7000+ on 127.0.0.1 can be bound.")
        key, sep, value = line.partition("=")
        if sep and key in ("zmq_url", "web_url"):
            urls[key] = value
    return urls["zmq_url"], urls["web_url"]


def _start_server(timeout: float = _START_TIMEOUT_S) -> tuple[subprocess.Popen, str, str]:
    """Start a loopback-only meshcat server that dies with this process; ``(proc, zmq_url, web_url)``.

    The server runs in its own session and process group (a Ctrl-C in the terminal reaches only us;
    :func:`_terminate_process_tree` stops the whole group).
    """
    args, env = _server_command()
    proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=env, start_new_session=True)
    tail: collections.deque = collections.deque(maxlen=_OUTPUT_TAIL_LINES)
    lines: queue.Queue = queue.Queue()
    for stream, q in ((proc.stdout, lines), (proc.stderr, None)):
        threading.Thread(target=_drain, args=(stream, tail, q), name="meshcat-server-output", daemon=True).start()
    try:
        zmq_url, web_url = _read_urls(proc, lines, tail, timeout)
    except BaseException:
        _terminate_process_tree(proc)
        raise
    return proc, zmq_url, web_url


class MeshcatSession:
    """A meshcat visualizer plus the lifetime of the server it started.

    ``MeshcatSession()`` starts a local meshcat server subprocess
    (:mod:`autophoto.viz._meshcat_server`) whose every socket is bound to
    127.0.0.1 only: zmq on tcp://127.0.0.1:6000+, the web viewer and its
    websocket on http://127.0.0.1:7000+ (upstream meshcat's server listens on
    0.0.0.0 and [::]). The server runs in its own process group and dies with
    this process: :meth:`close` stops it (SIGTERM, then SIGKILL, of its group),
    and if this process is killed instead (SIGTERM, SIGKILL) the server gets
    Linux's parent-death SIGTERM (armed when the session is made in the main
    thread) or, on any platform, notices within 0.5 s that its parent pid
    changed, and exits; its ports are closed within about a second.
    ``MeshcatSession(zmq_url)`` connects to an already running server instead
    and never stops it. Use as a context manager or call :meth:`close`
    (idempotent, also registered with :mod:`atexit`).

    Attributes: ``vis`` (the ``meshcat.Visualizer``), ``server_proc`` (the
    server's ``subprocess.Popen`` or ``None``), ``zmq_url``, ``web_url``.
    """

    def __init__(self, zmq_url: str | None = None):
        mc = _meshcat()
        self._closed = False
        self.server_proc: subprocess.Popen | None = None
        if zmq_url is None:
            self.server_proc, zmq_url, _ = _start_server()
        atexit.register(self.close)
        try:
            # meshcat prints "You can open the visualizer ..." to stdout: keep it quiet.
            with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
                warnings.simplefilter("ignore", DeprecationWarning)
                self.vis = mc.Visualizer(zmq_url=zmq_url)  # connects; never starts upstream's server
        except BaseException:
            self.close()
            raise
        window = self.vis.window
        self.zmq_url: str = window.zmq_url
        self.web_url: str = window.web_url
        try:
            import zmq

            window.zmq_socket.setsockopt(zmq.RCVTIMEO, _ZMQ_RCV_TIMEOUT_MS)
            window.zmq_socket.setsockopt(zmq.LINGER, 0)
        except Exception:  # pragma: no cover - best effort
            log.debug("could not set zmq socket options", exc_info=True)
        log.info("meshcat viewer at %s (zmq %s)", self.web_url, self.zmq_url)

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        """Close the zmq socket and terminate (and reap) the server we started. Idempotent."""
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(Exception):
            atexit.unregister(self.close)
        window = getattr(getattr(self, "vis", None), "window", None)
        sock = getattr(window, "zmq_socket", None)
        if sock is not None:
            with contextlib.suppress(Exception):
                sock.close(linger=0)
        if self.server_proc is not None:
            _terminate_process_tree(self.server_proc)

    def __enter__(self) -> MeshcatSession:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        pid = None if self.server_proc is None else self.server_proc.pid
        return f"<MeshcatSession {state} web_url={getattr(self, 'web_url', None)!r} server_pid={pid}>"


def open_visualizer() -> MeshcatSession:
    """Start a local meshcat server and return its :class:`MeshcatSession`."""
    return MeshcatSession()


def _as_vis(vis):
    """Accept a :class:`MeshcatSession` wherever a ``meshcat.Visualizer`` is expected."""
    return vis.vis if isinstance(vis, MeshcatSession) else vis


# --------------------------------------------------------------------------- #
# small geometry helpers
# --------------------------------------------------------------------------- #
def _rgb_int(rgb: Sequence[float]) -> int:
    r, g, b = (int(round(float(np.clip(c, 0.0, 1.0)) * 255)) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def _homogeneous(rot: np.ndarray, pos: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rot
    T[:3, 3] = pos
    return T


def _rot_z(yaw_rad: float) -> np.ndarray:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


_ROT_Y_TO_Z = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # Rx(+90 deg): y -> z


def _with_intrinsic(geometry, T: np.ndarray):
    """Give a meshcat geometry an intrinsic (object-local) 4x4 transform.

    meshcat writes ``intrinsic_transform().flatten()`` (row-major) into the
    three.js object matrix, which three.js reads column-major, hence the
    transpose.
    """
    Tc = np.array(T, dtype=np.float64).T.copy()
    geometry.intrinsic_transform = lambda: Tc
    return geometry


def _pose_tuple(p: Any) -> tuple[float, float, float]:
    if hasattr(p, "x") and hasattr(p, "y"):
        return float(p.x), float(p.y), float(p.yaw_deg)
    x, y, yaw = p[0], p[1], p[2]
    return float(x), float(y), float(yaw)


def _camera_T(x: float, y: float, yaw_deg: float, height: float) -> np.ndarray:
    """World transform of a camera frame: +x forward (along yaw), +y left, +z up."""
    return _homogeneous(_rot_z(math.radians(yaw_deg)), (x, y, height))


def _frustum_local(depth: float = FRUSTUM_DEPTH, fov_deg: float = 90.0) -> np.ndarray:
    """(16, 3) line-segment endpoints of a square pyramid, apex at 0, looking along +x."""
    half = depth * math.tan(math.radians(fov_deg) / 2.0)
    corners = np.array(
        [[depth, half, half], [depth, -half, half], [depth, -half, -half], [depth, half, -half]]
    )
    apex = np.zeros(3)
    segs = []
    for i in range(4):
        segs += [apex, corners[i]]
    for i in range(4):
        segs += [corners[i], corners[(i + 1) % 4]]
    return np.array(segs, dtype=np.float64)


def _frustum_segments(
    x: float, y: float, yaw_deg: float, camera_height: float = 1.5,
    fov_deg: float = 90.0, depth: float = FRUSTUM_DEPTH,
) -> np.ndarray:
    """(16, 3) world-frame line-segment endpoints of the camera frustum at a pose."""
    T = _camera_T(x, y, yaw_deg, camera_height)
    local = _frustum_local(depth, fov_deg)
    return local @ T[:3, :3].T + T[:3, 3]


def _billboard_local_T(distance: float = 0.6, rise: float = 0.45) -> np.ndarray:
    """Billboard pose in the camera frame: in front of and above the camera, facing it.

    The billboard is a thin meshcat box (x: thickness, y: image height,
    z: image width); three.js draws the image upright and unmirrored on its +x
    face when seen from +x with +y up. So local +x -> towards the camera (-fwd),
    local +y -> world up, local +z -> (-fwd) x up (= camera left).
    """
    fwd = np.array([1.0, 0.0, 0.0])
    up = np.array([0.0, 0.0, 1.0])
    R = np.column_stack([-fwd, up, np.cross(-fwd, up)])
    return _homogeneous(R, fwd * distance + up * rise)


def _billboard_object(view: np.ndarray, width: float = 0.6):
    mc = _meshcat()
    g = mc.geometry
    img = np.asarray(view)
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[:, :, :3]
    img = _downscale(img, MAX_VIEW_PX)
    h, w = img.shape[:2]
    height = width * h / max(w, 1)
    tex = g.ImageTexture(g.PngImage(_png_bytes(img)))
    mat = g.MeshBasicMaterial(color=0xFFFFFF, map=tex)
    return g.Mesh(g.Box([0.004, height, width]), mat)


# --------------------------------------------------------------------------- #
# MuJoCo model
# --------------------------------------------------------------------------- #
def _texture_image(model, texid: int) -> np.ndarray:
    w, h, nc = int(model.tex_width[texid]), int(model.tex_height[texid]), int(model.tex_nchannel[texid])
    adr = int(model.tex_adr[texid])
    return np.asarray(model.tex_data[adr : adr + w * h * nc], dtype=np.uint8).reshape(h, w, nc)


def _geom_extent2(model, gid: int) -> tuple[float, float]:
    """The two largest full extents of a geom (for uniform texture repeat)."""
    import mujoco

    t = int(model.geom_type[gid])
    s = model.geom_size[gid]
    if t == mujoco.mjtGeom.mjGEOM_PLANE:
        ext = [2 * s[0] if s[0] > 0 else INFINITE_PLANE_EXTENT, 2 * s[1] if s[1] > 0 else INFINITE_PLANE_EXTENT]
    elif t == mujoco.mjtGeom.mjGEOM_BOX:
        ext = sorted((2 * s[:3]).tolist(), reverse=True)[:2]
    elif t == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        ext = sorted((2 * s[:3]).tolist(), reverse=True)[:2]
    elif t in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE):
        ext = [2 * math.pi * s[0], 2 * s[1]]
    else:
        r = float(model.geom_rbound[gid]) or 1.0
        ext = [2 * r, 2 * r]
    return float(ext[0]), float(ext[1])


def _geom_texture(model, gid: int, matid: int, cache: dict):
    """meshcat ImageTexture for the geom's RGB 2D texture, or None."""
    import mujoco

    texid = -1
    for role in (mujoco.mjtTextureRole.mjTEXROLE_RGB, mujoco.mjtTextureRole.mjTEXROLE_RGBA):
        texid = int(model.mat_texid[matid, int(role)])
        if texid >= 0:
            break
    if texid < 0 or int(model.tex_type[texid]) != int(mujoco.mjtTexture.mjTEXTURE_2D):
        return None
    if int(model.tex_nchannel[texid]) not in (1, 3, 4):
        return None
    g = _meshcat().geometry
    key_img = ("img", texid)
    if key_img not in cache:
        img = _downscale(_texture_image(model, texid), MAX_TEXTURE_PX)
        cache[key_img] = g.PngImage(_png_bytes(img))
    rep = np.asarray(model.mat_texrepeat[matid], dtype=np.float64)
    if bool(model.mat_texuniform[matid]):
        eu, ev = _geom_extent2(model, gid)
        rep = rep * np.array([eu, ev])
    repeat = [round(float(rep[0]), 4) or 1.0, round(float(rep[1]), 4) or 1.0]
    key_tex = ("tex", texid, repeat[0], repeat[1])
    if key_tex not in cache:
        cache[key_tex] = g.ImageTexture(
            cache[key_img], wrap=[_THREE_REPEAT_WRAPPING, _THREE_REPEAT_WRAPPING], repeat=repeat
        )
    return cache[key_tex]


def _geom_material(model, gid: int, textures: bool, cache: dict):
    g = _meshcat().geometry
    matid = int(model.geom_matid[gid])
    rgba = np.asarray(model.mat_rgba[matid] if matid >= 0 else model.geom_rgba[gid], dtype=np.float64)
    emissive = matid >= 0 and float(model.mat_emission[matid]) > 0
    tex = _geom_texture(model, gid, matid, cache) if (textures and matid >= 0) else None
    opacity = float(np.clip(rgba[3], 0.0, 1.0))
    key = ("mat", _rgb_int(rgba), round(opacity, 4), emissive, None if tex is None else tex.uuid)
    if key not in cache:
        cls = g.MeshBasicMaterial if emissive else g.MeshPhongMaterial
        cache[key] = cls(color=_rgb_int(rgba), opacity=opacity, transparent=opacity < 1.0, map=tex)
    return cache[key]


def _geom_shapes(model, gid: int) -> list[tuple[str | None, Any]]:
    """meshcat geometries (with intrinsic transforms) for one MuJoCo geom.

    Returns ``[(None, geometry)]`` for single-part geoms, ``[(name, geometry), ...]``
    for multi-part ones (capsules), ``[]`` for unsupported types.
    """
    import mujoco

    g = _meshcat().geometry
    G = mujoco.mjtGeom
    t = int(model.geom_type[gid])
    s = np.asarray(model.geom_size[gid], dtype=np.float64)
    if t == G.mjGEOM_PLANE:
        sx = 2 * s[0] if s[0] > 0 else INFINITE_PLANE_EXTENT
        sy = 2 * s[1] if s[1] > 0 else INFINITE_PLANE_EXTENT
        return [(None, g.Box([float(sx), float(sy), PLANE_THICKNESS]))]
    if t == G.mjGEOM_BOX:
        return [(None, g.Box([float(2 * s[0]), float(2 * s[1]), float(2 * s[2])]))]
    if t == G.mjGEOM_SPHERE:
        return [(None, g.Sphere(float(s[0])))]
    if t == G.mjGEOM_ELLIPSOID:
        return [(None, g.Ellipsoid([float(s[0]), float(s[1]), float(s[2])]))]
    if t == G.mjGEOM_CYLINDER:
        cyl = g.Cylinder(float(2 * s[1]), float(s[0]))
        return [(None, _with_intrinsic(cyl, _homogeneous(_ROT_Y_TO_Z, (0, 0, 0))))]
    if t == G.mjGEOM_CAPSULE:
        r, hl = float(s[0]), float(s[1])
        cyl = _with_intrinsic(g.Cylinder(2 * hl, r), _homogeneous(_ROT_Y_TO_Z, (0, 0, 0)))
        cap0 = _with_intrinsic(g.Sphere(r), _homogeneous(np.eye(3), (0, 0, -hl)))
        cap1 = _with_intrinsic(g.Sphere(r), _homogeneous(np.eye(3), (0, 0, hl)))
        return [("cyl", cyl), ("cap0", cap0), ("cap1", cap1)]
    if t == G.mjGEOM_MESH:
        mid = int(model.geom_dataid[gid])
        if mid < 0:
            return []
        va, vn = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
        fa, fn = int(model.mesh_faceadr[mid]), int(model.mesh_facenum[mid])
        if vn == 0 or fn == 0:
            return []
        verts = np.asarray(model.mesh_vert[va : va + vn], dtype=np.float32)
        faces = np.asarray(model.mesh_face[fa : fa + fn], dtype=np.uint32)
        return [(None, g.TriangularMeshGeometry(verts, faces))]
    return []  # hfield, sdf, ... are not drawn


def show_model(
    vis,
    model,
    prefix: str = "scene",
    textures: bool = False,
    hide: Callable[[int], bool] | None = None,
    *,
    data=None,
) -> int:
    """Draw every visible geom of a compiled ``mujoco.MjModel`` under ``vis[prefix]``.

    Each geom goes to ``f"{prefix}/g{geom_id}"`` (capsules have the children
    ``cyl``, ``cap0``, ``cap1``). Anything previously under ``prefix`` is
    deleted first. Poses come from ``data.geom_xpos``/``geom_xmat`` when a
    (forwarded) ``data`` is given; otherwise forward kinematics is run on a
    fresh ``MjData`` at ``qpos0`` (for world-body geoms that is exactly
    ``model.geom_pos``/``geom_quat``).

    Drawn types: plane (thin box; infinite -> 20 x 20 m), box, sphere,
    ellipsoid, cylinder, capsule, mesh. hfield/sdf geoms and fully transparent
    geoms (alpha 0) are skipped. Colour is the material rgba when the geom has
    a material, else the geom rgba; alpha < 1 is transparent; emissive
    materials use an unlit (always bright) material. With ``textures=True`` 2D
    RGB textures are uploaded (downscaled to :data:`MAX_TEXTURE_PX`, repeat from
    ``mat_texrepeat``, multiplied by the geom's extent when ``texuniform``).

    ``hide(geom_id) -> bool`` skips geoms (e.g. ceilings). Returns the number
    of geoms drawn.
    """
    import mujoco

    vis = _as_vis(vis)
    if data is None:
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
    xpos = np.asarray(data.geom_xpos, dtype=np.float64)
    xmat = np.asarray(data.geom_xmat, dtype=np.float64).reshape(-1, 3, 3)

    root = vis[prefix]
    root.delete()
    cache: dict = {}
    drawn = 0
    for gid in range(model.ngeom):
        if hide is not None and hide(gid):
            continue
        matid = int(model.geom_matid[gid])
        alpha = float(model.mat_rgba[matid, 3] if matid >= 0 else model.geom_rgba[gid, 3])
        if alpha <= 0.0:
            continue
        shapes = _geom_shapes(model, gid)
        if not shapes:
            continue
        material = _geom_material(model, gid, textures, cache)
        node = root[f"g{gid}"]
        for name, geometry in shapes:
            (node if name is None else node[name]).set_object(geometry, material)
        node.set_transform(_homogeneous(xmat[gid], xpos[gid]))
        drawn += 1
    return drawn


# --------------------------------------------------------------------------- #
# trajectories
# --------------------------------------------------------------------------- #
def _line_segments(points: np.ndarray, color: int):
    g = _meshcat().geometry
    pts = np.asarray(points, dtype=np.float32).T.copy()  # (3, N)
    return g.LineSegments(g.PointsGeometry(pts), g.LineBasicMaterial(color=int(color)))


def _check_views(views, n_poses: int) -> list | None:
    if views is None:
        return None
    views = list(views)
    if len(views) == 0:
        return None
    if len(views) not in (1, n_poses):
        raise InputError(f"views must have 1 or len(poses)={n_poses} entries, got {len(views)}")
    for v in views:
        a = np.asarray(v)
        if a.ndim != 3 or a.shape[2] not in (3, 4):
            raise InputError(f"views must be HxWx3 RGB arrays, got shape {a.shape}")
    return views


def show_trajectory(
    vis,
    poses,
    views=None,
    camera_height: float = 1.5,
    prefix: str = "trajectory",
    color=0xFF3366,
    fov_deg: float = 90.0,
) -> None:
    """Draw a camera trajectory under ``vis[prefix]``.

    ``poses``: objects with ``.x, .y, .yaw_deg`` or ``(x, y, yaw_deg)`` tuples.
    Draws ``{prefix}/path`` (polyline at camera height), ``{prefix}/frustums``
    (a small frustum per pose), ``{prefix}/last`` (the last frustum, in white),
    ``{prefix}/start`` and ``{prefix}/end`` (spheres: green at the start, gold at
    the last pose, the capture of an episode) and, if ``views`` (HxWx3 uint8 RGB; one per pose, or a single one) is
    given, ``{prefix}/view``: the last view as an image billboard in front of
    and above the last camera, facing it. Only these children of ``prefix`` are
    replaced, so ``{prefix}/camera`` (see :func:`animate_trajectory`) survives.
    """
    g = _meshcat().geometry
    vis = _as_vis(vis)
    ps = [_pose_tuple(p) for p in poses]
    views = _check_views(views, len(ps))
    root = vis[prefix]
    for child in ("path", "frustums", "last", "view", "start", "end"):
        root[child].delete()
    if not ps:
        return
    tf = _meshcat().transformations
    for child, (x, y, _), mcolor in (("start", ps[0], START_COLOR), ("end", ps[-1], END_COLOR)):
        root[child].set_object(g.Sphere(MARKER_RADIUS), g.MeshLambertMaterial(color=int(mcolor)))
        root[child].set_transform(tf.translation_matrix([x, y, camera_height]))
    pts = np.array([[x, y, camera_height] for x, y, _ in ps], dtype=np.float64)
    if len(ps) >= 2:
        path_geom = g.PointsGeometry(pts.astype(np.float32).T.copy())
        root["path"].set_object(g.Line(path_geom, g.LineBasicMaterial(color=int(color))))
    segs = np.concatenate([_frustum_segments(x, y, yaw, camera_height, fov_deg) for x, y, yaw in ps])
    root["frustums"].set_object(_line_segments(segs, color))
    root["last"].set_object(_line_segments(_frustum_segments(*ps[-1], camera_height, fov_deg), 0xFFFFFF))
    if views is not None:
        T = _camera_T(*ps[-1], camera_height) @ _billboard_local_T()
        root["view"].set_object(_billboard_object(views[-1]))
        root["view"].set_transform(T)


def animate_trajectory(
    vis,
    poses,
    fps: float = 4.0,
    prefix: str = "trajectory/camera",
    views=None,
    *,
    camera_height: float = 1.5,
    fov_deg: float = 90.0,
    color=0xFFCC00,
) -> None:
    """Animate a camera marker (frustum) along ``poses``, one pose per frame at ``fps``.

    The marker is drawn at ``vis[prefix]`` and a looping (forever) animation is
    set and started. Between frames the marker moves linearly; the last pose is
    held for one frame before the loop restarts. If ``views`` has one image per
    pose, the image taken at pose *i* is shown as a billboard riding with the
    camera during frame *i* (``{prefix}/views/v{i}``; visibility is animated);
    a single view is shown for the whole animation. Replaces any previous
    animation of this visualizer (meshcat holds one at a time).
    """
    mc = _meshcat()
    vis = _as_vis(vis)
    ps = [_pose_tuple(p) for p in poses]
    if not ps:
        raise InputError("animate_trajectory needs at least one pose")
    if not fps > 0:
        raise InputError(f"fps must be > 0, got {fps}")
    views = _check_views(views, len(ps))

    node = vis[prefix]
    node.delete()
    node.set_object(_line_segments(_frustum_local(FRUSTUM_DEPTH, fov_deg), color))
    node.set_transform(_camera_T(*ps[0], camera_height))

    view_paths: list[str] = []
    if views is not None:
        bb_T = _billboard_local_T()
        for i, v in enumerate(views):
            p = f"views/v{i}"
            node[p].set_object(_billboard_object(v))
            node[p].set_transform(bb_T)
            if i > 0:
                node[p].set_property("visible", False)
            view_paths.append(p)

    anim = mc.animation.Animation(default_framerate=float(fps))
    n = len(ps)
    for i, (x, y, yaw) in enumerate([*ps, ps[-1]]):  # extra key: hold the last pose one frame
        with anim.at_frame(vis, i) as frame:
            frame[prefix].set_transform(_camera_T(x, y, yaw, camera_height))
    if len(view_paths) > 1:
        for i, p in enumerate(view_paths):
            keys = {0: i == 0, i: True, i + 1: False, n: i == n - 1}
            for f in sorted(keys):
                with anim.at_frame(vis, f) as frame:
                    frame[f"{prefix}/{p}"].set_property("visible", "boolean", bool(keys[f]))
    vis.set_animation(anim, play=True, repetitions=float("inf"))


def overview_camera(vis, poses, roots: Sequence[str] = ("scene", "trajectory"), target_height: float = 1.0,
                    min_span: float = 3.0) -> tuple:
    """Open meshcat's view on ``poses`` from above and behind the first one, high enough to see
    the whole path over the walls (ceilings are expected hidden, see
    :func:`autophoto.viz.scene3d.show_scene`); stored in the scene, so a saved HTML opens on it.

    meshcat's orbit controls always look at (and orbit about) the world origin, whatever the
    camera's parent transform, so the drawing is moved instead: each of ``roots`` (the paths the
    scene and the trajectory were drawn under) is translated to put the path's centre,
    ``target_height`` m up, at the origin. Returns ``(target, eye)`` in the scene's own
    coordinates (metres, z up)."""
    vis = _as_vis(vis)
    ps = np.array([_pose_tuple(p) for p in poses], dtype=np.float64)
    if not len(ps):
        raise InputError("overview_camera needs at least one pose")
    centre = (ps[:, :2].min(0) + ps[:, :2].max(0)) / 2
    span = max(float(np.ptp(ps[:, 0])), float(np.ptp(ps[:, 1])), min_span)
    yaw = math.radians(ps[0, 2])
    back = -np.array([math.cos(yaw), math.sin(yaw)])
    target = np.array([centre[0], centre[1], target_height])
    eye = np.array([*(centre + back * (0.6 * span + 1.0)), target_height + 1.2 * span + 2.0])
    tf = _meshcat().transformations
    for root in roots:
        vis[root].set_transform(tf.translation_matrix((-target).tolist()))
    vis["/Cameras/default"].set_transform(np.eye(4))
    # the camera object sits in meshcat's y-up "rotated" frame: world (dx, dy, dz) is (dx, dz, -dy)
    d = eye - target
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(d[0]), float(d[2]), float(-d[1])])
    return tuple(target.tolist()), tuple(eye.tolist())


# --------------------------------------------------------------------------- #
# HTML export
# --------------------------------------------------------------------------- #
_EXTERNAL_REF = re.compile(
    r"<(?:script\b[^>]*?\bsrc|link\b[^>]*?\bhref)\s*=\s*[\"']?\s*(?:https?:)?//",
    re.IGNORECASE,
)


def save_html(vis, path) -> Path:
    """Write ``vis.static_html()`` (a self-contained offline viewer) to ``path`` atomically.

    Raises ``RuntimeError`` if the HTML loads a script or stylesheet from an
    external (http/https/protocol-relative) URL. Parent directories are
    created. Returns the path.
    """
    html = _as_vis(vis).static_html()
    m = _EXTERNAL_REF.search(html)
    if m is not None:
        snippet = html[m.start() : m.start() + 120]
        raise RuntimeError(f"meshcat HTML references an external URL: {snippet!r}")
    data = html.encode("utf-8")
    return atomic_write(Path(path), lambda f: f.write(data))
