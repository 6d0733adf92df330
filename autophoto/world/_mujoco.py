"""Importing mujoco with a clear error when no OpenGL backend can be loaded.

``import mujoco`` loads the OpenGL platform named by MUJOCO_GL at import time, so a
missing system library (libEGL, libOSMesa) fails there, with an error that does not
say what to install. :func:`import_mujoco` names the library and the fix.
"""

from __future__ import annotations

import ctypes.util
import os

import autophoto  # noqa: F401  (sets MUJOCO_GL=egl before mujoco is imported)

from ..errors import GLBackendError  # noqa: F401 - re-exported

_BACKENDS = {
    "egl": ("EGL", "libEGL.so.1", "apt install libegl1 libgl1-mesa-dri"),
    "osmesa": ("OSMesa", "libOSMesa.so", "apt install libosmesa6"),
    "glfw": ("glfw", "libglfw.so.3 and a display", "apt install libglfw3, and set DISPLAY"),
}


def gl_diagnosis(exc: BaseException) -> str:
    backend = os.environ.get("MUJOCO_GL", "(unset)")
    name, lib, fix = _BACKENDS.get(backend, _BACKENDS["egl"])
    found = ctypes.util.find_library(name)
    missing = f"the system library {lib} was not found" if found is None else f"{lib} is present but failed"
    return (
        f"MuJoCo could not set up OpenGL with MUJOCO_GL={backend}: {missing} ({type(exc).__name__}: {exc}). "
        f"Fix: {fix}; or choose another backend, e.g. MUJOCO_GL=egl (needs libEGL.so.1: apt install libegl1 "
        f"libgl1-mesa-dri) or MUJOCO_GL=osmesa (needs libOSMesa.so: apt install libosmesa6)."
    )


def import_mujoco():
    try:
        import mujoco
    except (ImportError, AttributeError, OSError, RuntimeError) as exc:
        raise GLBackendError(gl_diagnosis(exc)) from exc
    return mujoco
