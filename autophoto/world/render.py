"""Rendering views: RGB, depth (metres) and segmentation (object and category ids).

``Renderer(scene, width, height).render(pose) -> View``. The camera stands
:data:`~autophoto.constants.CAMERA_HEIGHT_M` above the floor, level, with a 90 degree
horizontal field of view (paper, Sec. 6). Quality settings are chosen by measurement
(../shared/MEASURED.md): no shadow map, no multisampling; RGB and depth come from one
render pass, segmentation from a second (only when asked for).

Multiprocessing: once a process has created an OpenGL context, children made by
``fork`` hang inside MuJoCo's EGL context creation. Children forked from such a process
get a clear error instead; use :func:`mp_context` (``forkserver``) or ``spawn``.
"""

from __future__ import annotations

import math
import multiprocessing
import os
from dataclasses import dataclass

import numpy as np

import autophoto  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

from ..constants import CAMERA_HEIGHT_M, CAMERA_HFOV_DEG
from ..errors import InputError, InputTypeError, RenderError  # noqa: F401 - re-exported
from ._mujoco import GLBackendError, gl_diagnosis, import_mujoco

_STATE = {"gl_created": False, "forked_after_gl": False}


def _after_fork_in_child() -> None:
    if _STATE["gl_created"]:
        _STATE["forked_after_gl"] = True


os.register_at_fork(after_in_child=_after_fork_in_child)


def mp_context():
    """A multiprocessing context that is safe for rendering in children (forkserver)."""
    return multiprocessing.get_context("forkserver")


@dataclass
class View:
    """One rendered view. Arrays are (H, W[, 3])."""

    rgb: np.ndarray  # uint8 (H, W, 3)
    depth: np.ndarray | None  # float32 metres along the optical axis
    object_id: np.ndarray | None  # int32, -1 where nothing was hit
    category_id: np.ndarray | None  # int32 index into autophoto.world.CATEGORIES, -1 for none
    pose: object = None
    exposure: float = 1.0

    @property
    def shape(self) -> tuple[int, int]:
        return self.rgb.shape[:2]


def fovy_for(width: int, height: int, hfov_deg: float = CAMERA_HFOV_DEG) -> float:
    """Vertical field of view giving ``hfov_deg`` horizontally at this aspect."""
    return math.degrees(2 * math.atan(math.tan(math.radians(hfov_deg) / 2) * height / width))


def apply_exposure(rgb: np.ndarray, gain: float) -> np.ndarray:
    """Simulate a camera exposure change: linear gain, clipped to [0, 255]."""
    if gain == 1.0:
        return rgb
    if not gain > 0:
        raise InputError(f"exposure gain must be > 0, got {gain}")
    return np.clip(rgb.astype(np.float32) * gain + 0.5, 0, 255).astype(np.uint8)


class Renderer:
    """Offscreen renderer of one scene. Several may coexist in one process."""

    def __init__(self, scene, width: int = 128, height: int = 128, exposure: float = 1.0,
                 hfov_deg: float = CAMERA_HFOV_DEG, camera_height: float = CAMERA_HEIGHT_M):
        for n, v in (("width", width), ("height", height)):
            if not isinstance(v, (int, np.integer)) or not 8 <= v <= 4096:
                raise InputError(f"{n} must be an integer in [8, 4096], got {v!r}")
        if not exposure > 0:
            raise InputError(f"exposure gain must be > 0, got {exposure}")
        if _STATE["forked_after_gl"]:
            raise RenderError(
                "this process was forked from a process that had created an OpenGL context; MuJoCo would hang "
                "here. Start worker processes with the 'forkserver' or 'spawn' method "
                "(autophoto.world.render.mp_context() or multiprocessing.get_context('spawn'))."
            )
        try:
            mujoco = import_mujoco()
        except GLBackendError as exc:
            raise RenderError(str(exc)) from exc
        self._mj = mujoco
        self.scene = scene
        self.width, self.height = int(width), int(height)
        self.exposure = float(exposure)
        self.camera_height = float(camera_height)
        self.hfov_deg = float(hfov_deg)
        self.model = scene.compile()
        self.model.vis.global_.offwidth = max(self.width, self.model.vis.global_.offwidth)
        self.model.vis.global_.offheight = max(self.height, self.model.vis.global_.offheight)
        self.model.vis.global_.fovy = fovy_for(self.width, self.height, hfov_deg)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)  # required in mujoco 4 (camera and geom poses)
        try:
            self._gl = mujoco.GLContext(self.model.vis.global_.offwidth, self.model.vis.global_.offheight)
            self._gl.make_current()
            _STATE["gl_created"] = True
            self._ctx = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_50)
        except Exception as exc:  # depends on the machine's GL libraries
            raise RenderError(gl_diagnosis(exc)) from exc
        self._scn = mujoco.MjvScene(self.model, maxgeom=self.model.ngeom + 50)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._cam.distance = 1e-4
        self._cam.elevation = 0.0
        self._opt = mujoco.MjvOption()
        self._pert = mujoco.MjvPerturb()
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._depth = np.empty((self.height, self.width), dtype=np.float32)
        ext = self.model.stat.extent
        self._near = float(self.model.vis.map.znear * ext)
        self._far = float(self.model.vis.map.zfar * ext)
        self._closed = False

    # -------------------------------------------------------------------------------------
    def _setup(self, pose) -> None:
        mj = self._mj
        self._gl.make_current()
        x, y, yaw = _pose_xyz(pose)
        self._cam.lookat[:] = (x, y, self.camera_height)
        self._cam.azimuth = yaw
        mj.mjv_updateScene(self.model, self.data, self._opt, self._pert, self._cam, mj.mjtCatBit.mjCAT_ALL,
                           self._scn)

    def render_rgb(self, pose, exposure: float | None = None) -> np.ndarray:
        """RGB only (the fast path used by environments): uint8 (H, W, 3)."""
        return self.render(pose, depth=False, segmentation=False, exposure=exposure).rgb

    def render(self, pose, depth: bool = True, segmentation: bool = True, exposure: float | None = None) -> View:
        """A full :class:`View` of ``pose`` (a Pose or (x, y, yaw_deg))."""
        self._check_open()
        mj = self._mj
        self._setup(pose)
        self._scn.flags[mj.mjtRndFlag.mjRND_SEGMENT] = 0
        self._scn.flags[mj.mjtRndFlag.mjRND_IDCOLOR] = 0
        mj.mjr_render(self._rect, self._scn, self._ctx)
        mj.mjr_readPixels(self._rgb, self._depth if depth else None, self._rect, self._ctx)
        gain = self.exposure if exposure is None else exposure
        rgb = apply_exposure(np.flipud(self._rgb).copy(), gain)
        dep = None
        if depth:
            z = np.flipud(self._depth).astype(np.float64)
            n, f = self._near, self._far
            dep = (n * f / (f - z * (f - n))).astype(np.float32)
        obj = cat = None
        if segmentation:
            self._scn.flags[mj.mjtRndFlag.mjRND_SEGMENT] = 1
            self._scn.flags[mj.mjtRndFlag.mjRND_IDCOLOR] = 1
            mj.mjr_render(self._rect, self._scn, self._ctx)
            seg = np.empty((self.height, self.width, 3), dtype=np.uint8)
            mj.mjr_readPixels(seg, None, self._rect, self._ctx)
            self._scn.flags[mj.mjtRndFlag.mjRND_SEGMENT] = 0
            self._scn.flags[mj.mjtRndFlag.mjRND_IDCOLOR] = 0
            seg = np.flipud(seg).astype(np.int64)
            segid = seg[..., 0] + (seg[..., 1] << 8) + (seg[..., 2] << 16) - 1  # index into scn.geoms
            ng = self._scn.ngeom
            geom_of = np.full(ng + 1, -1, dtype=np.int64)
            for i in range(ng):
                g = self._scn.geoms[i]
                if g.objtype == mj.mjtObj.mjOBJ_GEOM:
                    geom_of[i] = g.objid
            segid = np.where((segid >= 0) & (segid < ng), segid, ng)
            gid = geom_of[segid]
            valid = gid >= 0
            obj = np.where(valid, self.scene.geom_object_id[np.maximum(gid, 0)], -1).astype(np.int32)
            cat = np.where(valid, self.scene.geom_category_id[np.maximum(gid, 0)], -1).astype(np.int32)
        return View(rgb, dep, obj, cat, pose, gain)

    # -------------------------------------------------------------------------------------
    def _check_open(self):
        if self._closed:
            raise RenderError("this Renderer was closed; create a new one")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            # free our GL objects in OUR context: freeing while another renderer's
            # context is current would delete that renderer's objects instead
            self._gl.make_current()
            self._ctx.free()
        except Exception:
            pass
        try:
            self._gl.free()
        except Exception:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def _pose_xyz(pose) -> tuple[float, float, float]:
    if hasattr(pose, "yaw_deg"):
        return float(pose.x), float(pose.y), float(pose.yaw_deg)
    try:
        x, y, yaw = pose
    except (TypeError, ValueError):
        raise InputTypeError(f"pose must be a Pose or an (x, y, yaw_deg) triple, got {pose!r}") from None
    return float(x), float(y), float(yaw)
