"""Environment settings as flat ``{key: value}`` mappings, derived from :class:`~autophoto.env.config.EnvConfig`.

What the Python API takes where a config's environment is changed (``cfg.with_env({...})``,
``ppo.preset(name, env={...})``, an evaluation's ``env_kwargs``) and what results record (the
changes from EnvConfig's defaults). A key is an EnvConfig field name, or ``reward.<field>`` for a
field of its :class:`~autophoto.env.rewards.RewardConfig`; a value is checked against the field's
choices and by EnvConfig itself. Nothing here names a field: a field added to EnvConfig (or
RewardConfig) is a setting at once. (The command line spells the same knobs ``--env.tau-k 50``,
``--env.reward.no-time-penalty``: its options are generated from the dataclasses.)

    >>> apply(EnvConfig(), {"tau_k": 50, "reward.time_penalty": False}).reward.time_penalty
    False
    >>> changes(apply(EnvConfig(), {"tau_k": 50}))
    {'tau_k': 50}
"""

from __future__ import annotations

import dataclasses
import functools
import json
import typing
from collections.abc import Iterable, Mapping

from ..errors import SettingError  # noqa: F401 - SettingError re-exported
from .config import CHOICES, RANGES, RETIRED, RETIRED_AT, TAU_RULES, EnvConfig  # noqa: F401 - TAU_RULES re-exported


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


def _unknown(key: str) -> SettingError:
    if key in RETIRED:
        return SettingError(f"{key!r} is no longer a setting: every scene is built in the one world there is "
                            f"(docs/worlds.md); drop {key}")
    return SettingError(f"unknown environment setting {key!r}; the keys are EnvConfig's fields and reward.<field> "
                        f"of its RewardConfig: {', '.join(keys())}")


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


__all__ = ["SettingError", "choices", "ranges", "keys", "field_names", "apply", "changes", "changes_from",
           "stored", "TAU_RULES"]
