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

__version__ = "0.2.0"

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

from ._lazy import exports  # noqa: E402 - after the MUJOCO_GL choice

#: the names most scripts need, loaded on first use (``import autophoto`` stays light)
__getattr__, __dir__, __all__ = exports(__name__, globals(), {
    "make_scene": ".world.scenes", "Scene": ".world.scenes", "split_seeds": ".world.scenes",
    "Renderer": ".world.render", "View": ".world.render",
    "Pose": ".world.navigation", "Navigator": ".world.navigation", "ACTIONS": ".world.navigation",
    "Scorer": ".aesthetics.model", "load_weights": ".aesthetics.model",
    "EnvConfig": ".env.config", "RewardConfig": ".env.rewards", "AutoPhotoEnv": ".env.photo_env",
    "load_agent": ".agents.ppo",
    "PolicyPhotographer": ".runtime.photographer", "MujocoBody": ".runtime.body", "run": ".runtime.body",
    "evaluate": ".evaluation.protocol",
}, eager=("__version__",))
