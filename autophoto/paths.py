"""Where things are: the package, its shipped artifacts and the default caches (one place, so
that no module writes these paths again). A leaf: it imports nothing of the package."""

from __future__ import annotations

from pathlib import Path

#: the installed autophoto package
PACKAGE_DIR = Path(__file__).resolve().parent
#: the artifacts shipped inside it, each with its JSON card
WEIGHTS_DIR = PACKAGE_DIR / "weights"
SHIPPED_AESTHETIC = WEIGHTS_DIR / "aesthetic-cpu.pt"
SHIPPED_VEN = WEIGHTS_DIR / "aesthetic-cpu-ven.pt"
SHIPPED_AESTHETIC_W2 = WEIGHTS_DIR / "aesthetic-cpu-w2.pt"  # world 2
SHIPPED_VEN_W2 = WEIGHTS_DIR / "aesthetic-cpu-w2-ven.pt"  # world 2's VEN-like model (Table I, the study)
SHIPPED_AGENT = WEIGHTS_DIR / "agent-cpu.pt"
SHIPPED_AGENT_W2 = WEIGHTS_DIR / "agent-cpu-w2.pt"  # world 2, trained on aesthetic-cpu-w2
SHIPPED_IMITATION = WEIGHTS_DIR / "imitation-cpu.pt"
SHIPPED_IMITATION_W2 = WEIGHTS_DIR / "imitation-cpu-w2.pt"  # world 2, on aesthetic-cpu-w2's features
#: the shipped chain of each world (autophoto.world.WORLDS): the aesthetic model, the VEN-like model, the
#: agent and the imitation policy trained in it; what every default reads for the world it runs in
SHIPPED_CHAINS = {
    1: {"aesthetic": SHIPPED_AESTHETIC, "ven": SHIPPED_VEN, "agent": SHIPPED_AGENT, "imitation": SHIPPED_IMITATION},
    2: {"aesthetic": SHIPPED_AESTHETIC_W2, "ven": SHIPPED_VEN_W2, "agent": SHIPPED_AGENT_W2,
        "imitation": SHIPPED_IMITATION_W2},
}


def shipped(kind: str, world: int = 1) -> Path:
    """The shipped artifact ``kind`` ('aesthetic', 'ven', 'agent', 'imitation') of ``world``."""
    if world not in SHIPPED_CHAINS:
        raise ValueError(f"no shipped chain for world {world!r}; worlds: {', '.join(map(str, SHIPPED_CHAINS))}")
    chain = SHIPPED_CHAINS[world]
    if kind not in chain:
        raise ValueError(f"unknown shipped artifact {kind!r}; known: {', '.join(chain)}")
    return chain[kind]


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


#: the default view-bank cache (relative to the working directory, like every run folder)
BANK_CACHE = "runs/banks"
