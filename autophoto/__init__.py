"""AutoPhoto: autonomous aesthetic photo capture with reinforcement learning.

A reproduction of AlZayer, Lin and Bala, "AutoPhoto: Aesthetic Photo Capture using
Reinforcement Learning" (IROS 2021) in procedurally generated MuJoCo homes.

Importing the package sets ``MUJOCO_GL=egl`` when the user has not chosen a backend,
before :mod:`mujoco` is imported anywhere by the library (headless rendering).
"""

from __future__ import annotations

import os
import sys
import warnings

__version__ = "0.1.0"

if "MUJOCO_GL" not in os.environ:
    if "mujoco" in sys.modules:  # too late to choose: mujoco read MUJOCO_GL at import
        warnings.warn(
            "mujoco was imported before autophoto and MUJOCO_GL is unset; autophoto could not select "
            "the headless 'egl' backend. Import autophoto first or set MUJOCO_GL=egl.",
            RuntimeWarning,
            stacklevel=2,
        )
    else:
        os.environ["MUJOCO_GL"] = "egl"

_LAZY = {
    "make_scene": "autophoto.world.scenes",
    "Scene": "autophoto.world.scenes",
    "split_seeds": "autophoto.world.scenes",
    "Renderer": "autophoto.world.render",
    "View": "autophoto.world.render",
    "Pose": "autophoto.world.navigation",
    "Navigator": "autophoto.world.navigation",
    "ACTIONS": "autophoto.world.navigation",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'autophoto' has no attribute {name!r}")


__all__ = ["__version__", *_LAZY]
