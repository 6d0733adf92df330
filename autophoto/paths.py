"""Where things are: the package, its shipped artifacts and the default caches (one place, so
that no module writes these paths again). A leaf: it imports nothing of the package."""

from __future__ import annotations

from pathlib import Path

#: the installed autophoto package
PACKAGE_DIR = Path(__file__).resolve().parent
#: the artifacts shipped inside it, each with its JSON card
WEIGHTS_DIR = PACKAGE_DIR / "weights"
SHIPPED_AESTHETIC = WEIGHTS_DIR / "aesthetic-cpu.pt"  # the aesthetic model every default scores with
SHIPPED_VEN = WEIGHTS_DIR / "aesthetic-cpu-ven.pt"  # the VEN-like model (Table I, the study)
SHIPPED_AGENT = WEIGHTS_DIR / "agent-cpu.pt"  # the agent, trained on SHIPPED_AESTHETIC's features
SHIPPED_IMITATION = WEIGHTS_DIR / "imitation-cpu.pt"  # the imitation policy, on the same features
#: the shipped chain: the aesthetic model, the VEN-like model, the agent and the imitation policy
#: trained with them; what every default reads
SHIPPED_CHAIN = {"aesthetic": SHIPPED_AESTHETIC, "ven": SHIPPED_VEN, "agent": SHIPPED_AGENT,
                 "imitation": SHIPPED_IMITATION}


def shipped(kind: str) -> Path:
    """The shipped artifact ``kind`` ('aesthetic', 'ven', 'agent', 'imitation')."""
    if kind not in SHIPPED_CHAIN:
        raise ValueError(f"unknown shipped artifact {kind!r}; known: {', '.join(SHIPPED_CHAIN)}")
    return SHIPPED_CHAIN[kind]


def resolve_shipped(path) -> Path:
    """``path``, unless it is relative, names no file from the working directory, and is a shipped
    file as the repository spells it (``autophoto/weights/NAME``): then that file of this package.
    Records made at the repository's root (a grid's configuration, a card) name the shipped
    models that way; resolved here, they are found from any folder (a notebook runs in
    ``notebooks/``) and from an installed package."""
    p = Path(path)
    if p.is_absolute() or p.exists() or p.parts[:2] != ("autophoto", "weights") or len(p.parts) != 3:
        return p
    return WEIGHTS_DIR / p.name


#: the last commit that ships (and reads) what the homes' retired first looks made: its world-1
#: chain, and results and settings of that time (docs/worlds.md)
RETIRED_AT = "e700ec45a7be"
#: the default view-bank cache (relative to the working directory, like every run folder)
BANK_CACHE = "runs/banks"
