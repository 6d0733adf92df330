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

import ast
import importlib
import importlib.util
import signal
import sys
import threading

from ..errors import AutoPhotoError, InputError

#: command words -> "module:Class" in this package (imported when that command runs)
COMMANDS = {
    ("scenes", "gallery"): "scenes:Gallery", ("scenes", "show"): "scenes:Show", ("scenes", "info"): "scenes:Info",
    ("tour",): "scenes:Tour",
    ("bench", "render"): "bench:Render", ("bench", "env"): "bench:Env", ("bench", "decide"): "bench:Decide",
    ("bench", "train"): "bench:Train",
    ("data", "ava-like"): "data:AvaLike", ("data", "cpc-like"): "data:CpcLike",
    ("aesthetics", "train"): "aesthetics:Train", ("aesthetics", "ablate-loss"): "aesthetics:AblateLoss",
    ("aesthetics", "evaluate"): "aesthetics:Evaluate",
    ("bank", "build"): "bank:Build", ("bank", "levels"): "bank:Levels",
    ("train",): "train:Train",
    ("agent", "export"): "train:Export", ("agent", "import"): "train:Import",
    ("imitation", "train"): "imitation:Train",
    ("evaluate",): "evaluate:Evaluate", ("breakdown",): "evaluate:Breakdown", ("compare",): "evaluate:Compare",
    ("study",): "study:Study", ("study", "serve"): "studyweb:Serve", ("study", "simulate"): "studyweb:Simulate",
    ("study", "analyze"): "studyweb:Analyze",
    ("ablate",): "ablate:Ablate",
    ("reproduce",): "reproduce:Reproduce",
    ("capture",): "capture:Capture",
}
ALIASES = {"demo": "capture"}
GROUPS = {"scenes": "generate, inspect and show scenes", "bench": "benchmarks (ratios against a baseline)",
          "data": "synthetic AVA-like and CPC-like sets (rated by the simulated panel)",
          "aesthetics": "train and evaluate the aesthetic model", "bank": "view banks and local thresholds",
          "agent": "agent files: export to / import from SB3 zips", "imitation": "the Imitation Learning baseline"}


def summary(words: tuple) -> str:
    """A command's one-line help: the first line of its class's docstring, read from the module's
    source (``autophoto --help`` imports no command)."""
    mod, cls = COMMANDS[words].split(":")
    spec = importlib.util.find_spec(f"{__name__}.{mod}")
    with open(spec.origin, encoding="utf-8") as f:
        tree = ast.parse(f.read())
    node = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls)
    return (ast.get_docstring(node) or "").strip().splitlines()[0]


def command_class(words: tuple):
    mod, cls = COMMANDS[words].split(":")
    return getattr(importlib.import_module(f"{__name__}.{mod}"), cls)


def overview(prefix: tuple = ()) -> str:
    """``autophoto [GROUP] --help``: the commands (of a group), each with its summary."""
    rows = []
    for words in COMMANDS:
        if words[: len(prefix)] != prefix:
            continue
        if not prefix and len(words) > 1 and words[0] in GROUPS:
            if (words[0], "*") not in [r[0] for r in rows]:
                rows.append(((words[0], "*"), GROUPS[words[0]]))
            continue
        rows.append((words, summary(words)))
    seen = []
    for w, text in rows:
        name = " ".join(x for x in w if x != "*") + (" ..." if w[-1] == "*" else "")
        seen.append(f"  {name:24s} {text}")
    title = "autophoto " + " ".join(prefix) if prefix else "autophoto"
    return (f"usage: {title} COMMAND [OPTIONS]  (`{title} COMMAND --help` for its options)\n\n"
            + ("AutoPhoto: aesthetic photo capture in MuJoCo homes\n\n" if not prefix else "")
            + "commands:\n" + "\n".join(seen))


def resolve(argv: list[str]) -> tuple[tuple, list[str]]:
    """``(command words, its options)`` of a command line; InputError for an unknown command."""
    argv = [ALIASES.get(argv[0], argv[0])] + argv[1:] if argv else argv
    for n in (2, 1):
        if tuple(argv[:n]) in COMMANDS:
            words = tuple(argv[:n])
            if n == 1:  # `autophoto study --db X analyze`: the word of a command of the group, misplaced
                late = [a for a in argv[1:] if (words[0], a) in COMMANDS]
                if late:
                    raise InputError(f"put `{late[0]}` right after `{words[0]}`: autophoto {words[0]} {late[0]} "
                                     f"[options] (the options before it are `autophoto {words[0]}`'s)")
            return words, argv[n:]
    prefix = tuple(a for a in argv[:1] if not a.startswith("-"))
    known = sorted({w[0] for w in COMMANDS} | set(ALIASES))
    if prefix and prefix[0] in GROUPS:
        subs = [w[1] for w in COMMANDS if w[0] == prefix[0]]
        raise InputError(f"autophoto {prefix[0]} takes a command: {', '.join(subs)} (autophoto {prefix[0]} --help)")
    raise InputError(f"unknown command {' '.join(argv[:1]) or '(none)'!r}; commands: {', '.join(known)} "
                     "(autophoto --help)")


def parse_command(argv: list[str]):
    """The command object of a command line (options parsed and checked; not run)."""
    from ._base import parse, set_command_line

    words, rest = resolve(argv)
    set_command_line(argv)
    cls = command_class(words)
    # a command whose defaults come from a preset (train --preset paper) picks them first
    default = cls.default_for(rest) if hasattr(cls, "default_for") else None
    return parse(cls, rest, "autophoto " + " ".join(words), default=default)


def help_text(words: tuple = (), columns: int = 100) -> str:
    """What ``autophoto WORDS --help`` prints (the overview for no words), ``columns`` wide."""
    import contextlib
    import io
    import os

    if not words:
        return overview()
    out, old = io.StringIO(), os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(columns)
    try:
        with contextlib.redirect_stdout(out):
            try:
                parse_command([*words, "--help"])
            except SystemExit:
                pass
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    return out.getvalue()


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


def _help(argv: list[str]) -> bool:
    """Print the overview for ``autophoto [GROUP] [--help]``; False when argv names a command."""
    words = tuple(a for a in argv if not a.startswith("-"))
    if not words or (len(words) == 1 and words[0] in GROUPS and (words[0],) not in COMMANDS):
        if words or not argv or argv[0] in ("-h", "--help"):
            print(overview(words))
            return True
    return False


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
        if _help(argv):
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
