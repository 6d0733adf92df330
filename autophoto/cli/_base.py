"""What every command shares: options parsed by tyro from a dataclass, typed values with their
ranges, output paths checked before any work, and the command line a card records.

A command is a frozen dataclass: its docstring is the command's help, each field an option (its
docstring the option's help, its type the parsing and the range), and ``run()`` calls the library
and prints. A config field (an :class:`~autophoto.agents.ppo.AgentConfig`, an
:class:`~autophoto.env.config.EnvConfig`) is an option group, its fields spelt ``--env.tau-k``.
"""

import contextlib
import io
import os
import re
from typing import ClassVar

import tyro

from ..errors import InputError
from ._paths import check_out, check_outputs, refuse_existing  # noqa: F401 - the commands' toolkit
from ._types import (  # noqa: F401 - the commands' toolkit
    Family,
    Float,
    ImageSide,
    Int,
    Many,
    MaybeFamily,
    MaybeSeed,
    MaybeSeeds,
    NEnvs,
    Pose,
    Seed,
    Seeds,
    Split,
    seeds,
)

#: every command's parsing: a switch is one flag (``--resume``; ``--no-lstm`` where it is on by default)
CONFIG = (tyro.conf.FlagCreatePairsOff,)
_COMMAND: list[list[str]] = [[]]  # the running command's words and options, as a card records them


def set_command_line(argv: list[str]) -> None:
    """Remember the running command line (what :meth:`Command.invocation` records)."""
    _COMMAND[0] = list(argv)


def preset_of(argv: list[str], presets, default: str = "cpu") -> str:
    """The ``--preset NAME`` of a command line (a command's defaults are that preset's), checked."""
    name = default
    for i, a in enumerate(argv):
        if a == "--preset" and i + 1 < len(argv):
            name = argv[i + 1]
        elif a.startswith("--preset="):
            name = a.split("=", 1)[1]
    if name not in presets:
        raise InputError(f"--preset {name}: unknown preset; choose from {', '.join(presets)}")
    return name


def names(text: str | None) -> list[str] | None:
    """A comma-separated list of names (None: None)."""
    return None if text is None else [n.strip() for n in text.split(",") if n.strip()]


class Command:
    """A command's base: ``OUTPUTS`` (field -> 'dir', 'file', 'image' or 'prefix') are checked
    before ``run()``; :meth:`invocation` is the command line as a card records it."""

    OUTPUTS: ClassVar[dict] = {}
    #: the flags a card's recorded command leaves out
    NOT_RECORDED: ClassVar[tuple] = ()

    def run(self) -> int:  # pragma: no cover - each command has one
        raise NotImplementedError

    def invocation(self) -> str:
        drop = set(self.NOT_RECORDED)
        return " ".join(["autophoto"] + [a for a in _COMMAND[0] if a not in drop])


def _condensed(box: str) -> str:
    """tyro's error box as one line: its message, without the frame and the help that follows it."""
    text = re.sub(r"\x1b\[[0-9;]*m", "", box)
    lines = []
    for line in text.splitlines():
        if "╭" in line:  # the box's title
            continue
        inner = line.strip().strip("│╰╯").strip()
        if not inner or set(inner) <= set("─━"):
            if lines:
                break
            continue
        lines.append(inner)
    msg = " ".join(lines)
    return re.sub(r"^Error parsing ", "", msg) or text.strip()


def parse(cls, argv: list[str], prog: str, default=None):
    """``cls`` (a command's dataclass) from ``argv``, tyro doing the parsing. ``--help`` prints the
    help and exits 0; a usage error or a value a config refuses raises :class:`InputError`, one line."""
    err = io.StringIO()
    cols = os.environ.get("COLUMNS")
    helping = "-h" in argv or "--help" in argv
    if not helping:
        os.environ["COLUMNS"] = "10000"  # an error on one line
    try:
        with contextlib.redirect_stderr(err):
            return tyro.cli(cls, args=argv, prog=prog, default=default, config=CONFIG)
    except SystemExit as e:
        if e.code in (0, None):
            raise
        raise InputError(f"{_condensed(err.getvalue())} (see {prog} --help)") from None
    finally:
        if cols is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = cols


def weights_of(path) -> str:
    """``--weights``, or the shipped aesthetic model."""
    from ..paths import shipped

    return path or str(shipped("aesthetic"))


def scorer_of(path):
    """The aesthetic model of ``--weights`` (None: the environment's default, the shipped one)."""
    if path is None:
        return None
    from ..aesthetics.model import Scorer, load_weights

    return Scorer(load_weights(path))
