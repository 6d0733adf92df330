"""The options' types: numbers with their range, seeds, scene families and splits, poses, each
parsed and checked as tyro reads it, its range shown in the help (``INT[1..64]``)."""

from typing import Annotated

import tyro
from tyro.constructors import PrimitiveConstructorSpec

from ..constants import MAX_SEED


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
