"""Lazy public names for a package: ``from autophoto.aesthetics import Scorer`` works, and
``dir(autophoto.aesthetics)`` lists it, without importing torch until the name is used.

In a package's ``__init__``::

    from .._lazy import exports
    __getattr__, __dir__, __all__ = exports(__name__, globals(), {"Scorer": ".model", ...})
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from types import ModuleType


def exports(package: str, namespace: dict, lazy: Mapping[str, str], eager: tuple = ()):
    """``(__getattr__, __dir__, __all__)`` of ``package``: each name of ``lazy`` is imported from
    its module (relative to ``package``) on first use and then kept in ``namespace``; ``eager`` names
    are already in it. ``__all__`` lists both, eager first; ``dir()`` shows them and the
    package's modules imported so far."""
    lazy = dict(lazy)
    clash = sorted(set(lazy) & set(eager))
    if clash:
        raise ValueError(f"{package}: {', '.join(clash)} listed as both eager and lazy")

    def __getattr__(name: str):
        if name in lazy:
            value = getattr(importlib.import_module(lazy[name], package), name)
            namespace[name] = value  # later lookups are plain attribute reads
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    public = [*eager, *lazy]

    def __dir__():
        # the public names and the package's own subpackages/modules already imported, not the
        # helpers the __init__ happens to hold (os, sys, exports...)
        subs = {n for n, v in namespace.items() if not n.startswith("_")
                and isinstance(v, ModuleType) and v.__name__.startswith(package + ".")}
        return sorted(set(public) | subs)

    return __getattr__, __dir__, public
