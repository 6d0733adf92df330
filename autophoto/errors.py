"""The library's own exceptions, in one place (a leaf: it imports nothing of the package).

Every error a user can cause (a bad argument, setting or value, a file that is missing, foreign or
corrupt, an output that would be overwritten, something this machine lacks) is an
:class:`AutoPhotoError`; its message names the problem and the fix, and ``autophoto`` prints it as one
``autophoto: error: ...`` line (exit 2). Anything else that escapes a command is a bug of autophoto
and is shown with its traceback. Errors of the calling code's logic (a call out of order, a method
that breaks the evaluation protocol's contract) stay built-in exceptions, like any bug.

Each class also subclasses the built-in it replaces (:class:`InputError` is a ValueError,
:class:`MissingFileError` a FileNotFoundError, ...), and the gymnasium errors where an environment
raises them, so ``except ValueError`` and the like keep working. The modules that raise them
re-export them. :func:`load_error` words the reason a file did not load, for those messages.

    AutoPhotoError
    +-- InputError (ValueError): a bad argument, setting, value or file content
    |   +-- DatasetError, ThresholdError, SettingError, ArtifactError
    +-- InputTypeError (TypeError): an argument of the wrong type
    +-- MissingFileError (FileNotFoundError): a file or folder the user named is not there
    +-- OutputExistsError (FileExistsError): an output that is not overwritten
    +-- OperationError (RuntimeError): a valid request that cannot be carried out here
    |   +-- GLBackendError -- RenderError; EnvWorkerError; StageError
    +-- CheckpointError (RuntimeError): an agent file or checkpoint that cannot be used
    |   +-- RunExistsError; RunConfigError (also a ValueError)
    +-- ResetNeeded, EnvClosedError (gymnasium's errors, RuntimeError)
    +-- StudyError: a study server's refusal (a participant's request)
"""

from __future__ import annotations

import re

import gymnasium as gym


# -- the base and the general kinds ---------------------------------------------------------------
class AutoPhotoError(Exception):
    """The base of every error a user can cause; ``autophoto`` reports it in one line (exit 2)."""


class InputError(AutoPhotoError, ValueError):
    """A bad argument, setting or value, or a file whose content is not what it should be (the
    message names the value or the file, and the fix)."""


class InputTypeError(AutoPhotoError, TypeError):
    """An argument of the wrong type (the message says which type to pass)."""


class MissingFileError(AutoPhotoError, FileNotFoundError):
    """A file or folder the user named (or a command needs) is not there: the message says how to
    make it."""


class OutputExistsError(AutoPhotoError, FileExistsError):
    """An output path holds something autophoto does not overwrite: choose another path."""


class OperationError(AutoPhotoError, RuntimeError):
    """A valid request that cannot be carried out here: something this machine lacks (a GL backend,
    a codec, Ray, a server that does not start) or the work found too little (too few
    demonstrations, rollouts); the message says what to change."""


# -- world --------------------------------------------------------------------------------------
class GLBackendError(OperationError):
    """No OpenGL backend could be loaded or used."""


class RenderError(GLBackendError):
    """Rendering is impossible here (no GL backend, a forked child, a closed renderer)."""


# -- aesthetics ---------------------------------------------------------------------------------
class DatasetError(InputError):
    """A dataset file is missing or malformed (the message names the file, line and fix)."""


# -- env ----------------------------------------------------------------------------------------
class ThresholdError(InputError):
    """The local region is too small to define tau."""


class SettingError(InputError):
    """A setting that is not an EnvConfig field, or a value its field does not take (the message
    names the key, the keys allowed and how to write it)."""


class ResetNeeded(AutoPhotoError, gym.error.ResetNeeded, RuntimeError):
    """``step`` before the first ``reset()`` or after the episode ended: call ``reset()``."""


class EnvClosedError(AutoPhotoError, gym.error.ClosedEnvironmentError, RuntimeError):
    """The environment was closed: make a new one."""


class EnvWorkerError(OperationError):
    """An environment worker (a process or a Ray actor) cannot go on: it died more often than
    its restarts allow, could not be started or placed, or Ray is missing for ``--ray``."""


# -- agents and files ---------------------------------------------------------------------------
class CheckpointError(AutoPhotoError, RuntimeError):
    """An agent file or training checkpoint that cannot be used (corrupt, foreign, mismatched)."""


# -- run folders (autophoto.runs) ----------------------------------------------------------------
class RunExistsError(CheckpointError):
    """The output folder already holds a run: continue it (--resume), replace it (--overwrite) or
    choose another --out. A :class:`CheckpointError`, so callers of the trainers catch either."""


class RunConfigError(CheckpointError, ValueError):
    """A run (or checkpoint) cannot be continued: it was made with another configuration. Both a
    :class:`CheckpointError` (PPO, behaviour cloning) and a ValueError (aesthetic training,
    evaluation), as those raised before the run layer."""


class ArtifactError(InputError):
    """A file does not match the SHA-256 its card records (corrupt, truncated or edited)."""


# -- the study and the chain ----------------------------------------------------------------------
class StudyError(AutoPhotoError):
    """A request the study refuses: ``status`` is the HTTP status (4xx), ``str()`` says why."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = int(status)

    def __reduce__(self):
        return type(self), (self.status, str(self))


class StageError(OperationError):
    """A stage of ``autophoto reproduce`` failed, or cannot run; the message names the stage and the
    command to rerun."""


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


__all__ = ["load_error", "AutoPhotoError", "InputError", "InputTypeError", "MissingFileError", "OutputExistsError",
           "OperationError", "GLBackendError", "RenderError", "DatasetError", "RunExistsError", "ThresholdError",
           "SettingError", "ResetNeeded", "EnvClosedError", "EnvWorkerError", "CheckpointError", "RunConfigError",
           "ArtifactError", "StudyError", "StageError"]
