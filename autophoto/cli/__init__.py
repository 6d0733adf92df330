"""The ``autophoto`` command.

    autophoto scenes gallery --family apartments --seeds 0-7 --out gallery.png
    autophoto tour --out out/tour
    autophoto train --preset cpu --out runs/agent-cpu [--resume] [--env.reward.no-score-diff]
    autophoto evaluate --split apartments/test --split lofts/test --json out.json [--env.tau-k 50]
    autophoto study --split lofts/test --json study.json
    autophoto capture --family lofts --seed 2003 --out out/capture
    autophoto reproduce --plan                                     # the whole chain (make reproduce)

Every command is a dataclass in a module of this package (its docstring the command's help, its
fields the options, parsed by tyro); a command that builds environments or trains takes its
config's fields as options (``--env.tau-k 50``, ``--total-steps 1000``), so a field added to a
config is an option at once, with the config's own checks. ``autophoto COMMAND --help`` lists them.
"""

import signal
import sys
import threading

from ..errors import AutoPhotoError
from ._registry import (  # noqa: F401 - the package's interface
    ALIASES,
    COMMANDS,
    GROUPS,
    command_class,
    help_text,
    overview,
    parse_command,
    print_overview,
    resolve,
    summary,
)

_SIGINT_SEEN: list[bool] = []


def _note_sigint(signum, frame):
    """Python's own SIGINT behaviour (raise KeyboardInterrupt), remembering that it happened: a
    Ctrl-C that lands inside a C extension's import (``import mujoco`` at the first render) comes
    back as an ImportError, which would otherwise be reported as a broken OpenGL install."""
    _SIGINT_SEEN.append(True)
    signal.default_int_handler(signum, frame)


def _interrupted() -> int:
    # a second Ctrl-C (or one still pending) while the process winds down must not turn the
    # exit into a death by SIGINT: we have answered the first one
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    print("\nautophoto: interrupted", file=sys.stderr)
    return 130


def internal_error_line() -> str:
    """The line printed under the traceback of an error that is not an :class:`AutoPhotoError`."""
    from .. import __version__

    return (f"autophoto: internal error (a bug in autophoto {__version__}): please report it with the command "
            "and the traceback above")


def main(argv=None) -> int:
    """The ``autophoto`` command: 0 when it succeeds; 2 and one ``autophoto: error: ...`` line for
    a usage error or any :class:`~autophoto.errors.AutoPhotoError` (an error the user can fix) or an
    error of the OS; 130 on Ctrl-C; 1, the traceback and :func:`internal_error_line` for anything
    else (a bug)."""
    from ._base import check_outputs

    argv = list(sys.argv[1:] if argv is None else argv)
    _SIGINT_SEEN.clear()
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not where SIGINT is ignored
        signal.signal(signal.SIGINT, _note_sigint)
    try:
        if print_overview(argv):
            return 0
        cmd = parse_command(argv)
        check_outputs(cmd)  # an unwritable path fails now, not after the work
        return int(cmd.run() or 0)
    except AutoPhotoError as e:  # what the user can fix: one line, no traceback
        if _SIGINT_SEEN:  # the error is the interrupt, seen through an extension module
            return _interrupted()
        print(f"autophoto: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # from the OS (a disk full, a permission denied, a path that changed): one line
        if _SIGINT_SEEN:
            return _interrupted()
        where = f"{e.filename}: " if e.filename else ""
        print(f"autophoto: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: the command saved what it saves on interrupt; no traceback
        return _interrupted()
    except Exception:  # anything else is a bug of autophoto: its traceback, and how to report it
        if _SIGINT_SEEN:
            return _interrupted()
        import traceback

        traceback.print_exc()
        print(internal_error_line(), file=sys.stderr)
        return 1
    finally:
        if signal.getsignal(signal.SIGINT) is _note_sigint:
            signal.signal(signal.SIGINT, signal.default_int_handler)


__all__ = ["main", "parse_command", "help_text", "overview", "command_class", "resolve", "summary", "COMMANDS",
           "ALIASES", "GROUPS", "internal_error_line"]
