"""The versions of the software that produced a result or an artifact (a leaf: any layer may import it).

One record for every card and results file: the aesthetic model's and the agents' cards and the
Table II results all carry :func:`versions`.
"""

from __future__ import annotations

import platform
from importlib import metadata

from . import __version__

# Distributions recorded, keyed by their import name ('stable-baselines3' -> 'stable_baselines3').
RECORDED = ("torch", "mujoco", "gymnasium", "stable-baselines3", "sb3-contrib", "numpy")


def versions() -> dict:
    """``{'python', 'torch', 'mujoco', 'gymnasium', 'stable_baselines3', 'sb3_contrib', 'numpy',
    'autophoto'}`` as plain strings (None where a distribution is not installed)."""
    out = {"python": platform.python_version()}
    for dist in RECORDED:
        try:
            out[dist.replace("-", "_")] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist.replace("-", "_")] = None
    out["autophoto"] = __version__
    return out


__all__ = ["versions", "RECORDED"]
