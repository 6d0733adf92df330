"""Environment settings as flat ``key=value`` pairs, derived from :class:`~autophoto.env.config.EnvConfig`.

What ``autophoto ... --set KEY=VALUE`` parses (into an agent's or an imitation run's ``env``),
and what an evaluation's ``env_kwargs`` hold. A key is an EnvConfig field name, or
``reward.<field>`` for a field of its :class:`~autophoto.env.rewards.RewardConfig`; a value is
parsed by the field's annotated type (bool, int, float, str, a path, ``none`` for an optional
field, a JSON list for a tuple, a JSON object for a dataclass such as ``reward``), and checked
against the field's choices (:func:`choices`: ``mode`` from ``MODES``, ``features`` from
``FEATURES``...), a number against the field's range (:func:`ranges`, EnvConfig's own table
:data:`~autophoto.env.config.RANGES`) and by EnvConfig itself. Nothing here names a field: a field added to EnvConfig
(or RewardConfig) is a setting at once.

    >>> parse_assignment("reward.time_penalty=0")
    ('reward.time_penalty', False)
    >>> apply(EnvConfig(), {"tau_k": 50, "reward.time_penalty": False}).reward.time_penalty
    False
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path

from ..errors import InputError, SettingError  # noqa: F401 - SettingError re-exported
from .config import CHOICES, RANGES, RETIRED, RETIRED_AT, TAU_RULES, EnvConfig  # noqa: F401 - TAU_RULES re-exported

EXAMPLE = "--set reward.time_penalty=0"
_TRUE, _FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off")


def choices() -> dict[str, tuple]:
    """``{key: allowed values}`` for the settings that take one of a few values."""
    return {k: tuple(v) for k, v in CHOICES.items()}


def ranges() -> dict:
    """``{key: Range}`` of the numeric settings (EnvConfig's table, :data:`~autophoto.env.config.RANGES`)."""
    return dict(RANGES)


@functools.cache
def _field_types() -> dict[str, object]:
    """``{key: annotated type}`` of every setting; a dataclass field also has its sub-keys."""
    out: dict[str, object] = {}
    hints = typing.get_type_hints(EnvConfig)
    for f in dataclasses.fields(EnvConfig):
        tp = hints[f.name]
        out[f.name] = tp
        if _is_dataclass_type(tp):
            sub = typing.get_type_hints(tp)
            out.update({f"{f.name}.{g.name}": sub[g.name] for g in dataclasses.fields(tp)})
    return out


def _is_dataclass_type(tp) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def keys() -> tuple[str, ...]:
    """Every settable key, in EnvConfig's field order (``reward`` followed by ``reward.<field>``)."""
    return tuple(_field_types())


def field_names() -> tuple[str, ...]:
    """EnvConfig's field names (each a key)."""
    return tuple(f.name for f in dataclasses.fields(EnvConfig))


def describe_keys() -> str:
    """The keys with their types and choices, for ``--help`` and error messages."""
    ch = choices()
    parts = []
    for k, tp in _field_types().items():
        if _is_dataclass_type(tp):
            parts.append(f"{k} (a JSON object of {tp.__name__}'s fields)")
            continue
        parts.append(f"{k} ({'|'.join(map(str, ch[k])) if k in ch else _type_name(tp)})")
    return ", ".join(parts)


def _type_name(tp) -> str:
    args = [a for a in typing.get_args(tp) if a is not type(None)] if _is_union(tp) else [tp]
    names = [getattr(a, "__name__", str(a)) for a in args]
    return " or ".join(dict.fromkeys(names)) + (" or none" if _is_union(tp) and type(None) in typing.get_args(tp)
                                                else "")


def _is_union(tp) -> bool:
    return isinstance(tp, types.UnionType) or typing.get_origin(tp) is typing.Union


def _unknown(key: str) -> SettingError:
    if key in RETIRED:
        return SettingError(f"{key!r} is no longer a setting: every scene is built in the one world there is "
                            f"(docs/worlds.md); drop --set {key}=...")
    return SettingError(f"unknown environment setting {key!r}; the keys are EnvConfig's fields: {describe_keys()} "
                        f"(write KEY=VALUE, e.g. {EXAMPLE})")


# -- parsing ------------------------------------------------------------------------------------
def parse_value(key: str, text: str):
    """``text`` as the value of setting ``key`` (see the module docstring); SettingError if not."""
    types_ = _field_types()
    if key not in types_:
        raise _unknown(key)
    try:
        value = _parse(text, types_[key])
    except (ValueError, TypeError) as e:
        raise SettingError(f"{key}={text}: {e} (e.g. {_example(key)})") from None
    ch = choices().get(key)
    if ch is not None and value not in ch:
        raise SettingError(f"{key}={text}: must be one of {', '.join(map(str, ch))}")
    r = RANGES.get(key)
    if r is not None and value is not None and not r.contains(value):
        raise SettingError(f"{key}={text}: out of range; {key} must be {r.describe()} (e.g. {_example(key)})")
    return value


def _example(key: str) -> str:
    ch = choices().get(key)
    if ch:
        return f"--set {key}={ch[0]}"
    default = _defaults().get(key)
    if isinstance(default, bool):
        default = int(default)
    elif isinstance(default, tuple | list) or dataclasses.is_dataclass(default):
        default = json.dumps(_plain(default))
    return f"--set {key}={default}" if default is not None else f"--set {key}=none"


@functools.cache
def _defaults() -> dict:
    return changes_from(None, EnvConfig(), all_fields=True)


def _parse(text: str, tp):
    if _is_union(tp):
        args = typing.get_args(tp)
        if type(None) in args and text.strip().lower() in ("none", "null", ""):
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _parse(text, a)
            except (ValueError, TypeError) as e:
                errors.append(str(e))
        raise InputError(" or ".join(dict.fromkeys(errors)) or f"not a value of {tp}")
    if tp is bool:
        t = text.strip().lower()
        if t in _TRUE or t in _FALSE:
            return t in _TRUE
        raise InputError(f"must be a boolean (1/0, true/false, yes/no, on/off), got {text!r}")
    if tp is int:
        try:
            return int(text.strip())
        except ValueError:
            raise InputError(f"must be an integer, got {text!r}") from None
    if tp is float:
        try:
            v = float(text.strip())
        except ValueError:
            v = math.nan
        if not math.isfinite(v):
            raise InputError(f"must be a finite number, got {text!r}")
        return v
    if tp is str:
        return text
    if tp is Path:
        return str(Path(text))  # kept as text, so that configs stay JSON
    origin = typing.get_origin(tp) or tp
    if origin in (tuple, list):
        try:
            v = json.loads(text)
        except json.JSONDecodeError:
            raise InputError(f"must be a JSON list, got {text!r}") from None
        if not isinstance(v, list):
            raise InputError(f"must be a JSON list, got {text!r}")
        return _tuples(v)
    if _is_dataclass_type(tp):
        try:
            v = json.loads(text)
        except json.JSONDecodeError:
            v = None
        if not isinstance(v, dict):
            raise InputError(f"must be a JSON object of {tp.__name__}'s fields, got {text!r}")
        names = {g.name for g in dataclasses.fields(tp)}
        bad = sorted(set(v) - names)
        if bad:
            raise InputError(f"{tp.__name__} has no field(s) {', '.join(bad)}; its fields are {', '.join(sorted(names))}")
        return dataclasses.replace(tp(), **v)
    raise TypeError(f"settings of type {tp} are not supported")


def _tuples(v):
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


def parse_assignment(text: str) -> tuple[str, object]:
    """``"KEY=VALUE"`` -> ``(key, value)``, the value parsed and checked (see :func:`parse_value`)
    and the result accepted by EnvConfig; SettingError naming the key otherwise."""
    key, sep, value = str(text).partition("=")
    key = key.strip()
    if not sep or not key:
        raise SettingError(f"{text!r}: write KEY=VALUE with KEY one of EnvConfig's fields: {describe_keys()} "
                           f"(e.g. {EXAMPLE})")
    v = parse_value(key, value)
    apply(EnvConfig(), {key: v})  # EnvConfig's own checks (ranges, combinations), now
    return key, v


def format_assignment(key: str, value) -> str:
    """``"KEY=VALUE"`` that :func:`parse_assignment` reads back as ``(key, value)``."""
    if isinstance(value, bool):
        text = "1" if value else "0"
    elif value is None:
        text = "none"
    elif isinstance(value, str | Path):
        text = str(value)
    elif isinstance(value, int | float):
        text = repr(value)
    else:
        text = json.dumps(_plain(value), separators=(",", ":"))
    return f"{key}={text}"


def parse_settings(texts: Iterable[str] | None) -> dict:
    """``{key: value}`` of ``KEY=VALUE`` texts (a later one wins)."""
    out: dict = {}
    for t in texts or ():
        k, v = t if isinstance(t, tuple) else parse_assignment(t)
        out[k] = v
    return out


# -- applying and recording ---------------------------------------------------------------------
def apply(cfg: EnvConfig, settings: Mapping | None) -> EnvConfig:
    """``cfg`` with ``settings`` (flat keys as above; a dataclass field may also be given whole,
    as an instance or a mapping of its fields). EnvConfig's checks run; a bad value raises
    SettingError naming the key."""
    if not settings:
        return cfg
    types_ = _field_types()
    allowed = choices()
    top: dict = {}
    nested: dict[str, dict] = {}
    for k, v in settings.items():
        if k not in types_:
            raise _unknown(k)
        if k in allowed and v not in allowed[k]:
            raise SettingError(f"{k}={v!r}: must be one of {', '.join(map(str, allowed[k]))}")
        head, dot, sub = k.partition(".")
        if dot:
            nested.setdefault(head, {})[sub] = v
        elif _is_dataclass_type(types_[k]) and isinstance(v, Mapping):
            nested.setdefault(k, {}).update(v)
        else:
            top[k] = v
    try:
        for head, subs in nested.items():
            base = top.get(head, getattr(cfg, head))
            top[head] = dataclasses.replace(base, **subs)
        return dataclasses.replace(cfg, **top)
    except (TypeError, ValueError) as e:
        names = ", ".join(sorted(settings))
        raise SettingError(f"environment setting(s) {names}: {e}") from None


def changes_from(base: EnvConfig | None, cfg: EnvConfig, exclude: Iterable[str] = (),
                 all_fields: bool = False) -> dict:
    """The flat settings (JSON values) that turn ``base`` (default: EnvConfig's defaults) into
    ``cfg``, in field order, less the keys (or whole fields) in ``exclude``; ``all_fields``: every
    key, changed or not."""
    base = EnvConfig() if base is None else base
    skip = set(exclude)
    out: dict = {}
    for f in dataclasses.fields(EnvConfig):
        if f.name in skip:
            continue
        a, b = getattr(base, f.name), getattr(cfg, f.name)
        if dataclasses.is_dataclass(b) and not isinstance(b, type):
            for g in dataclasses.fields(b):
                k = f"{f.name}.{g.name}"
                if k not in skip and (all_fields or getattr(a, g.name, None) != getattr(b, g.name)):
                    out[k] = _plain(getattr(b, g.name))
        elif all_fields or a != b:
            out[f.name] = _plain(b)
    return out


def changes(cfg: EnvConfig, exclude: Iterable[str] = ()) -> dict:
    """The settings of ``cfg`` that differ from EnvConfig's defaults (see :func:`changes_from`)."""
    return changes_from(None, cfg, exclude)


def _plain(v):
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        v = dataclasses.asdict(v)
    return json.loads(json.dumps(v, default=str))


def route(settings: Mapping | None, own: Mapping[str, str], refused: Mapping[str, str] | None = None
          ) -> tuple[dict, dict]:
    """Split ``settings`` for a config that holds some environment knobs itself: ``({own field:
    value}, {the other settings})`` where ``own`` maps a setting key to the config's field.
    A key in ``refused`` raises SettingError with the reason given there (e.g. the command fixes
    ``mode``)."""
    mine, rest = {}, {}
    for k, v in (settings or {}).items():
        if k not in _field_types():
            raise _unknown(k)
        if refused and k in refused:
            raise SettingError(f"--set {k}: {refused[k]}")
        if k in own:
            mine[own[k]] = v
        else:
            rest[k] = v
    return mine, rest


def stored(settings: Mapping | None, where: str = "a stored configuration") -> dict:
    """``settings`` read from a file (a checkpoint's, a card's or a results file's): a retired key
    (:data:`~autophoto.env.config.RETIRED`) holding the one value it may still hold is dropped;
    any other value of it is refused, naming the commit that reads it."""
    out = dict(settings or {})
    for key, kept in RETIRED.items():
        if key in out:
            value = out.pop(key)
            if value != kept:
                raise SettingError(f"{where} was made with {key}={value!r}, which autophoto no longer builds "
                                   f"(docs/worlds.md); `git checkout {RETIRED_AT}` gives the version that reads it")
    return out


def as_pairs(settings: Mapping | None) -> tuple:
    """Settings as a sorted tuple of ``(key, value)`` pairs (for a frozen, hashable config)."""
    return tuple(sorted((str(k), _tuples(_plain(v))) for k, v in (settings or {}).items()))


__all__ = ["SettingError", "choices", "ranges", "keys", "field_names", "describe_keys", "parse_value", "parse_assignment",
           "format_assignment",
           "parse_settings", "apply", "changes", "changes_from", "route", "as_pairs", "stored", "TAU_RULES"]
