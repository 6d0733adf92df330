"""The library's own exceptions, in one place (a leaf: it imports nothing of the package).

Each subclasses the built-in the CLI turns into one ``autophoto: error: ...`` line (ValueError,
RuntimeError), and the gymnasium errors where an environment raises them, so callers may catch
either. Their messages name the problem and the fix; the modules that raise them re-export them.
:func:`load_error` words the reason a file did not load, for those messages.
"""

from __future__ import annotations

import re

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


class EnvWorkerError(RuntimeError):
    """An environment worker (a process or a Ray actor) cannot go on: it died more often than
    its restarts allow, could not be started or placed, or Ray is missing for ``--ray``."""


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


def load_error(e: BaseException) -> str:
    """``'Type: reason'`` of an exception raised while loading a file (``torch.load`` and the like),
    in one short line: the first sentence of its message. torch's advice to load a file that is not
    tensors-only with ``weights_only=False`` (which runs whatever code the file holds) is never
    passed on: such a file is said to hold Python objects, and which one when torch names it."""
    text = " ".join(str(e).split())
    if "weights only load failed" in text.lower() or "WeightsUnpickler" in text:
        m = re.search(r"WeightsUnpickler error:\s*(.*?)(?:\.\s|\s*Check the documentation|$)", text)
        detail = m.group(1).strip() if m else ""
        g = re.search(r"Unsupported global: GLOBAL (\S+)", detail)
        if g:
            return f"{type(e).__name__}: it holds the Python object {g.group(1)}, not only tensors and plain values"
        return f"{type(e).__name__}: not tensors and plain values only{f' ({detail})' if detail else ''}"
    sentences = [s for s in re.split(r"(?<=\.)\s+", text) if "weights_only" not in s]
    first = sentences[0][:200] if sentences else ""
    return f"{type(e).__name__}: {first}" if first else type(e).__name__


__all__ = ["load_error", "GLBackendError", "RenderError", "DatasetError", "RunExistsError", "ThresholdError", "ResetNeeded",
           "EnvClosedError", "EnvWorkerError", "CheckpointError", "RunConfigError", "ArtifactError"]
