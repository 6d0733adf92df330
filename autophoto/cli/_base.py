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
from pathlib import Path
from typing import Annotated, ClassVar

import tyro
from tyro.constructors import PrimitiveConstructorSpec

from ..constants import MAX_SEED
from ..errors import InputError

#: every command's parsing: a switch is one flag (``--resume``; ``--no-lstm`` where it is on by default)
CONFIG = (tyro.conf.FlagCreatePairsOff,)
_COMMAND: list[list[str]] = [[]]  # the running command's words and options, as a card records them


def set_command_line(argv: list[str]) -> None:
    """Remember the running command line (what :meth:`Command.invocation` records)."""
    _COMMAND[0] = list(argv)


def ranged(kind, lo=None, hi=None, none: bool = False) -> PrimitiveConstructorSpec:
    """How an option of type ``kind`` (int or float) in [lo, hi] is parsed; its range shows in the
    help (``INT[1..64]``) and in the error ('must be an integer in [1, 64], got '0''); ``none``: the
    text None is None (an optional value)."""
    noun = "an integer" if kind is int else "a number"
    bound = (f" in [{lo}, {hi}]" if lo is not None and hi is not None else f" >= {lo}" if lo is not None
             else f" <= {hi}" if hi is not None else "")
    shown = f"[{'' if lo is None else lo}..{'' if hi is None else hi}]" if (lo, hi) != (None, None) else ""

    def parse(args: list[str]):
        text = args[0]
        if none and text == "None":
            return None
        try:
            v = kind(text)
        except ValueError:
            v = None
        if v is None or v != v or (lo is not None and v < lo) or (hi is not None and v > hi):
            raise ValueError(f"must be {noun}{bound}, got {text!r}")
        return v

    return PrimitiveConstructorSpec(nargs=1, metavar=("{None}|" if none else "") + ("INT" if kind is int else "FLOAT")
                                    + shown, instance_from_str=parse, str_from_instance=lambda v: [str(v)],
                                    is_instance=lambda v: (none and v is None) or (isinstance(v, kind)
                                                                                  and not isinstance(v, bool)))


def Int(lo=None, hi=None, none: bool = False):  # noqa: N802 - a type
    """An integer option in [lo, hi] (``none``: or None, its default)."""
    return Annotated[int | None if none else int, ranged(int, lo, hi, none)]


def Float(lo=None, hi=None, none: bool = False):  # noqa: N802 - a type
    """A number option in [lo, hi] (``none``: or None)."""
    return Annotated[float | None if none else float, ranged(float, lo, hi, none)]


Seed = Int(0, MAX_SEED)  # every seed of the project is an integer in [0, MAX_SEED]
ImageSide = Int(8, 4096)  # what the renderer accepts (pixels a side)
NEnvs = Int(1, 256)
#: a repeatable option (``--split A --split B``)
Many = tyro.conf.UseAppendAction


def _checked(check, metavar: str, none: bool = False) -> PrimitiveConstructorSpec:
    """A text option checked by ``check`` (its ValueError is the error); ``none``: the text None is None."""
    def parse(args: list[str]):
        return None if none and args[0] == "None" else check(args[0])

    return PrimitiveConstructorSpec(nargs=1, metavar=("{None}|" if none else "") + metavar, instance_from_str=parse,
                                    str_from_instance=lambda v: [str(v)],
                                    is_instance=lambda v: isinstance(v, str) or (none and v is None))


def _family(text: str) -> str:
    from ..world.scenes import FAMILIES

    if text not in FAMILIES:
        raise ValueError(f"unknown scene family {text!r}; choose from {', '.join(FAMILIES)}")
    return text


def _split(text: str) -> str:
    from ..world.scenes import split_scenes

    split_scenes(text)  # raises ValueError naming the splits and the form
    return text


def _seeds(text: str) -> str:
    from ..world.scenes import parse_seeds

    parse_seeds(text)
    return text


Family = Annotated[str, _checked(_family, "FAMILY")]
Split = Annotated[str, _checked(_split, "SPLIT")]
#: seeds as written (``0-7``, ``1,3,5``); :func:`seeds` lists them
Seeds = Annotated[str, _checked(_seeds, "SEEDS")]
#: the same, optional (None when not given)
MaybeFamily = Annotated[str | None, _checked(_family, "FAMILY", none=True)]
MaybeSeeds = Annotated[str | None, _checked(_seeds, "SEEDS", none=True)]
MaybeSeed = Int(0, MAX_SEED, none=True)


def _pose(args: list[str]):
    import math

    text = args[0]
    if text == "None":
        return None
    try:
        pose = tuple(float(v) for v in text.split(","))
    except ValueError:
        pose = ()
    if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
        raise ValueError(f"must be X,Y,YAW (metres, metres, degrees; finite numbers), got {text!r}")
    return pose


#: a pose ``X,Y,YAW`` (metres, metres, degrees), optional
Pose = Annotated[tuple[float, float, float] | None, PrimitiveConstructorSpec(
    nargs=1, metavar="X,Y,YAW", instance_from_str=_pose, is_instance=lambda v: v is None or isinstance(v, tuple),
    str_from_instance=lambda v: ["None"] if v is None else [",".join(map(str, v))])]


def seeds(text: str) -> list[int]:
    from ..world.scenes import parse_seeds

    return parse_seeds(text)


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


# ------------------------------------------------------------------------------ paths, checked first
def _nearest_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _why_not_writable(path: Path, kind: str) -> str | None:
    """Why ``path`` cannot be written as a ``kind`` ('file' or 'dir'), or None when it can (nothing is created)."""
    if path.is_dir() and kind == "file":
        return "is a folder; give a file name"
    if path.exists() and not path.is_dir() and kind == "dir":
        return "is a file, not a folder"
    if path.exists():
        return None if os.access(path, os.W_OK) else "no write permission"
    base = _nearest_existing(path)
    if not base.is_dir():
        return f"cannot be created: {base} is a file, not a folder"
    if not os.access(base, os.W_OK | os.X_OK):
        return f"cannot be created: no write permission in {base}"
    return None


def check_out(value, flag: str, kind: str) -> None:
    """Raise InputError('--out PATH: why') when an output path cannot be written."""
    path = Path(value).expanduser()
    if kind == "image":
        from matplotlib.backend_bases import FigureCanvasBase

        if not path.is_dir() and path.suffix.lstrip(".").lower() not in FigureCanvasBase.get_supported_filetypes():
            what = f"unknown image type {path.suffix!r}" if path.suffix else "no image extension"
            raise InputError(f"{flag} {value}: {what}; end the name in .png, .pdf, .svg or .jpg")
        kind = "file"
    elif kind == "prefix":  # --checkpoint PATH writes PATH.<rule>.json
        path, kind = Path(f"{path}.moves.json"), "file"
    try:
        why = _why_not_writable(path, kind)
    except OSError as e:  # a name too long, a loop of links...
        why = e.strerror or str(e)
    if why:
        raise InputError(f"{flag} {value}: {why}")


def check_outputs(cmd) -> None:
    """Check every output path a command declared before it does any work."""
    for name, kind in cmd.OUTPUTS.items():
        value = getattr(cmd, name, None)
        if value:
            check_out(value, "--" + name.replace("_", "-"), kind)


def refuse_existing(path, flag: str = "--out") -> None:
    if Path(path).exists():
        raise InputError(f"{flag} {path} exists; choose another path or delete it first (nothing is overwritten)")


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
