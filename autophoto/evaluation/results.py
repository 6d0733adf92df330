"""The results file of ``autophoto evaluate --json``: its schema, and the one reader of it.

:class:`Results` is the schema of what :func:`~autophoto.evaluation.protocol.evaluate` writes
(``config``, ``episodes`` ``{method: [episode record]}``, ``methods``, ``versions``), as a pydantic
model with strict types: a number is a JSON number (never a string, never ``true``), a flag a
JSON boolean, a pose ``[x, y, yaw]`` three finite numbers, and every episode's scene one of the
scenes its ``config`` lists. :func:`read_results` reads a file (``.gz``: gzipped) and checks it
against the schema; every command that reads results files (``compare``, ``breakdown``,
``study --results``, ``study serve --results``) goes through it, and a file that does not fit is
refused in one line naming the file, the method, the episode and the field:

    >>> check_results({"config": {"scenes": [["lofts", 2000]]}, "episodes": ["autophoto"]}, "t2.json")
    Traceback (most recent call last):
    ...
    ValueError: t2.json: episodes: must be an object {method: [episode records]}, got a list; give a file written by `autophoto evaluate --json`

:func:`check_poses_in_scenes` adds what a study needs before it renders a photograph: every pose
inside its scene.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
    field_validator,
    model_validator,
)

from ..constants import MAX_SEED
from ..errors import InputError, MissingFileError

#: the schema of a results file, which it records as its ``config.protocol`` (what
#: :func:`~autophoto.evaluation.protocol.evaluate` writes); a file of another is refused
PROTOCOL = "autophoto-eval-v1"
HINT = "give a file written by `autophoto evaluate --json`"
WHAT = "results file (autophoto evaluate --json)"

Number = Annotated[StrictFloat, Field(allow_inf_nan=False)]  # a JSON number (an int is one too), finite
Count = Annotated[StrictInt, Field(ge=0)]
Seed = Annotated[StrictInt, Field(ge=0, le=MAX_SEED)]
PoseList = Annotated[list[Number], Field(min_length=3, max_length=3)]  # [x, y, yaw]


class _Schema(BaseModel):
    # fields this schema does not name are kept (later versions may add some); the file's own
    # dict is what the reader returns, so nothing is converted
    model_config = ConfigDict(extra="allow")


class EpisodeRecord(_Schema):
    """One episode (:func:`~autophoto.evaluation.protocol.episode_record`)."""

    scene: StrictStr
    family: StrictStr
    scene_seed: Seed
    episode: Count
    start_pose: PoseList
    final_pose: PoseList
    start_score: Number
    final_score: Number
    tau: Number
    success: StrictBool
    better_than_init: StrictBool
    steps: Count
    probes: Count
    collisions: Count
    forced_capture: StrictBool
    scene_tau: Number | None = None
    success_scene: StrictBool | None = None
    trajectory: list[PoseList] = []

    @model_validator(mode="after")
    def _scene_is_its_family_and_seed(self):
        if self.scene != f"{self.family}/{self.scene_seed}":
            raise InputError(f"its scene {self.scene!r} is not its family/scene_seed "
                             f"({self.family}/{self.scene_seed})")
        return self


class ResultsConfig(_Schema):
    """The protocol a results file was made with (what :func:`~autophoto.evaluation.protocol.evaluate`
    records); the scenes and the environment settings are what the readers use."""

    protocol: Literal["autophoto-eval-v1"] | None = None  # PROTOCOL (None: a file made by hand)
    scenes: Annotated[list[tuple[StrictStr, Seed]], Field(min_length=1)]
    episodes_per_scene: Count | None = None
    seed: Seed | None = None
    env_kwargs: dict[StrictStr, Any] = {}

    @field_validator("scenes")
    @classmethod
    def _known_families(cls, scenes):
        from ..world.scenes import FAMILIES

        for k, (family, _) in enumerate(scenes):
            if family not in FAMILIES:
                raise InputError(f"scene {k} has the unknown family {family!r} (families: {', '.join(FAMILIES)})")
        return scenes

    @field_validator("env_kwargs")
    @classmethod
    def _no_retired_setting(cls, kw):
        from ..env.settings import stored

        stored(kw, "its config.env_kwargs")
        return kw


class Results(_Schema):
    """A results file: ``config``, ``episodes`` ``{method: [episode record]}`` (each method's list
    non-empty, each episode's scene one of ``config.scenes``), and ``methods`` and ``versions`` as
    written."""

    config: ResultsConfig
    episodes: Annotated[dict[StrictStr, Annotated[list[EpisodeRecord], Field(min_length=1)]], Field(min_length=1)]
    methods: dict[StrictStr, Any] | None = None
    versions: dict[StrictStr, Any] | None = None

    @model_validator(mode="after")
    def _scenes_of_the_config(self):
        scenes = {f"{f}/{s}" for f, s in self.config.scenes}
        for m, recs in self.episodes.items():
            for i, r in enumerate(recs):
                if r.scene not in scenes:
                    listed = ", ".join(sorted(scenes)[:4]) + (", ..." if len(scenes) > 4 else "")
                    raise InputError(f"episode {i} of {m!r} is of scene {r.scene}, which its config.scenes does "
                                     f"not list ({listed})")
        return self


# ------------------------------------------------------------------------------ messages
def _where(loc: tuple) -> str:
    """'episode 3 of 'autophoto', start_pose[0]' for ``('episodes', 'autophoto', 3, 'start_pose', 0)``."""
    parts = [str(p) for p in loc]
    if parts[:1] == ["episodes"] and len(loc) >= 3 and isinstance(loc[2], int):
        head, rest = f"episode {loc[2]} of {loc[1]!r}", loc[3:]
    elif parts[:1] == ["episodes"] and len(loc) == 2:
        head, rest = f"episodes of {loc[1]!r}", ()
    else:
        head, rest = "", loc
    field = ""
    for p in rest:
        field += f"[{p}]" if isinstance(p, int) else (f".{p}" if field else str(p))
    return ", ".join(s for s in (head, field) if s)


def _short(v) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


_SAYS = {"list_type": "must be a list", "dict_type": "must be an object", "model_type": "must be an object",
         "tuple_type": "must be a list", "float_type": "must be a number", "int_type": "must be an integer",
         "bool_type": "must be true or false", "string_type": "must be a string",
         "finite_number": "must be a finite number"}
_POSES = (("start_pose",), ("final_pose",))


def _says(loc: tuple, kind: str, msg: str, ctx: Mapping) -> str:
    if loc == ("episodes",) and kind == "dict_type":
        return "must be an object {method: [episode records]}"
    if loc[-1:] in _POSES or (len(loc) >= 2 and loc[-2] == "trajectory"):
        if kind in ("list_type", "too_short", "too_long"):
            return "must be a list [x, y, yaw] of three numbers"
    if loc == ("config", "protocol"):
        return f"must be {PROTOCOL!r} (the results schema this autophoto reads)"
    if kind == "model_type" and loc[:1] == ("episodes",) and len(loc) == 3:
        return "must be an episode record (an object)"
    if kind == "too_short":
        return "must not be empty" if ctx.get("min_length") == 1 else f"must have at least {ctx.get('min_length')} items"
    return _SAYS.get(kind, msg[:1].lower() + msg[1:] if msg else kind)


def _describe(e: ValidationError, name: str) -> str:
    err = e.errors(include_url=False)[0]
    loc, kind, msg = tuple(err["loc"]), err["type"], str(err["msg"])
    if kind == "missing":
        where = _where(loc[:-1])
        what = f"{where} lacks {loc[-1]}" if where else f"no {loc[-1]!r}"
    elif kind == "value_error":
        what = ": ".join(s for s in (_where(loc), msg.removeprefix("Value error, ")) if s)
    else:
        input_ = err.get("input")
        if kind in ("too_short", "too_long") and isinstance(input_, list):
            got = f"{len(input_)} item{'s' if len(input_) != 1 else ''}"
        else:
            got = (f"a {type(input_).__name__}" if isinstance(input_, (dict, list)) and input_ else _short(input_))
        what = f"{_where(loc) or 'the file'}: {_says(loc, kind, msg, err.get('ctx') or {})}, got {got}"
    more = len(e.errors()) - 1
    return f"{name}: {what}{f' (and {more} more problems)' if more > 0 else ''}; {HINT}"


# ------------------------------------------------------------------------------ checking and reading
def check_results(results, name: str = "results", methods: Sequence[str] | None = None) -> dict:
    """``results`` (an evaluate results dict) itself, checked against :class:`Results`, and, with
    ``methods``, to hold episodes of each; ValueError naming ``name`` (the file), the method, the
    episode and the field otherwise."""
    try:
        Results.model_validate(results)
    except ValidationError as e:
        raise InputError(_describe(e, name)) from None
    read_as_one_world(results, name)
    have = results["episodes"]
    for m in methods or ():
        if m not in have:
            raise InputError(f"{name} holds no episodes of {m!r} (it has: {', '.join(have)})")
    return results


#: the first version whose scenes are all of one world: a results file of an earlier version is
#: of the retired looks unless its ``env_kwargs`` say otherwise (docs/worlds.md)
ONE_WORLD_SINCE = (0, 2)


def _version(text) -> tuple[int, ...] | None:
    try:
        return tuple(int(p) for p in str(text).split("+")[0].split(".")[:2])
    except ValueError:
        return None


def read_as_one_world(results: dict, name: str) -> None:
    """Refuse results an earlier version made in the looks that are gone; drop the stored setting
    that said they were made in the ones kept (:func:`autophoto.env.settings.stored`)."""
    from ..env.config import RETIRED, RETIRED_AT
    from ..env.settings import stored

    cfg = results["config"]
    if not isinstance(cfg, dict):
        return
    kw = dict(cfg.get("env_kwargs") or {})
    made = _version((results.get("versions") or {}).get("autophoto"))
    if made is not None and made < ONE_WORLD_SINCE and not set(RETIRED) & set(kw):
        raise InputError(f"{name} was made by autophoto {'.'.join(map(str, made))} in the homes' first looks, "
                         f"which autophoto no longer builds (docs/worlds.md); `git checkout {RETIRED_AT}` gives "
                         "the version that reads it, or evaluate again")
    if set(RETIRED) & set(kw):
        cfg["env_kwargs"] = stored(kw, name)


def read_results(path, methods: Sequence[str] | None = None) -> dict:
    """The results in file ``path`` (``.gz``: gzipped JSON, refused past
    :data:`~autophoto._io.MAX_JSON_GZ_BYTES` inflated; else JSON), checked (:func:`check_results`)."""
    from .._io import read_json, read_json_gz

    path = Path(path)
    if path.suffix == ".gz":
        if path.is_dir():
            raise InputError(f"{path} is a folder, not a {WHAT}")
        if not path.is_file():
            raise MissingFileError(f"{path}: no such {WHAT}")
        obj = read_json_gz(path)
    else:
        obj = read_json(path, WHAT)
    if not isinstance(obj, Mapping):
        raise InputError(f"{path}: a results file is a JSON object with 'config' and 'episodes', got a "
                         f"{type(obj).__name__}; {HINT}")
    return check_results(obj, str(path), methods)


def check_poses_in_scenes(results: Mapping, methods: Sequence[str], name: str = "results") -> None:
    """ValueError (naming ``name``, the method, the episode and the pose) unless every start and
    final pose of ``methods``' episodes lies inside its scene (the home's extent, the same in every
    world): what a study checks before it renders a photograph."""
    from ..world.scenes import make_scene

    bounds: dict = {}
    for m in methods:
        for i, r in enumerate(results["episodes"][m]):
            key = (str(r["family"]), int(r["scene_seed"]))
            if key not in bounds:
                bounds[key] = make_scene(*key).bounds
            x0, y0, x1, y1 = bounds[key]
            for field in ("start_pose", "final_pose"):
                x, y = (float(v) for v in r[field][:2])
                if not (x0 <= x <= x1 and y0 <= y <= y1):
                    raise InputError(f"{name}: episode {i} of {m!r}: its {field} {_short(r[field])} lies outside "
                                     f"{r['scene']} (x {x0:g} to {x1:g} m, y {y0:g} to {y1:g} m); {HINT}")


__all__ = ["PROTOCOL", "Results", "ResultsConfig", "EpisodeRecord", "check_results", "read_results", "check_poses_in_scenes",
           "read_as_one_world", "ONE_WORLD_SINCE"]


def read_episodes(path, methods) -> dict:
    """An ``evaluate --json`` file checked to hold the episodes of ``methods``, every pose inside
    its scene (:func:`read_results`, :func:`check_poses_in_scenes`): before any photograph is rendered."""
    res = read_results(path, methods)
    check_poses_in_scenes(res, methods, str(path))
    return res
