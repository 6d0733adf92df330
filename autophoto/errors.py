"""The library's own exceptions, in one place (a leaf: it imports nothing of the package).

Each subclasses the built-in the CLI turns into one ``autophoto: error: ...`` line (ValueError,
RuntimeError), and the gymnasium errors where an environment raises them, so callers may catch
either. Their messages name the problem and the fix; the modules that raise them re-export them.
"""

from __future__ import annotations

import gymnasium as gym


# -- world --------------------------------------------------------------------------------------
class GLBackendError(RuntimeError):
    """No OpenGL backend could be loaded or used."""


class RenderError(GLBackendError):
    """Rendering is impossible here (no GL backend, a forked child, a closed renderer)."""


# -- aesthetics ---------------------------------------------------------------------------------
class DatasetError(ValueError):
    """A dataset file is missing or malformed (the message names the file, line and fix)."""


# -- env ----------------------------------------------------------------------------------------
class ThresholdError(ValueError):
    """The local region is too small to define tau."""


class ResetNeeded(gym.error.ResetNeeded, RuntimeError):
    """``step`` before the first ``reset()`` or after the episode ended: call ``reset()``."""


class EnvClosedError(gym.error.ClosedEnvironmentError, RuntimeError):
    """The environment was closed: make a new one."""


# -- agents and files ---------------------------------------------------------------------------
class CheckpointError(RuntimeError):
    """An agent file or training checkpoint that cannot be used (corrupt, foreign, mismatched)."""


# -- run folders (autophoto.runs) ----------------------------------------------------------------
class RunExistsError(CheckpointError):
    """The output folder already holds a run: continue it (--resume), replace it (--overwrite) or
    choose another --out. A :class:`CheckpointError`, so callers of the trainers catch either."""


class RunConfigError(CheckpointError, ValueError):
    """A run (or checkpoint) cannot be continued: it was made with another configuration. Both a
    :class:`CheckpointError` (PPO, behaviour cloning) and a ValueError (aesthetic training,
    evaluation), as those raised before the run layer."""


class ArtifactError(ValueError):
    """A file does not match the SHA-256 its card records (corrupt, truncated or edited)."""


__all__ = ["GLBackendError", "RenderError", "DatasetError", "RunExistsError", "ThresholdError", "ResetNeeded",
           "EnvClosedError", "CheckpointError", "RunConfigError", "ArtifactError"]
