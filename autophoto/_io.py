"""Atomic file writes shared by every layer (checkpoints, cards, HTML, data files)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def atomic_write(path, write) -> Path:
    """``write(binary file object)`` into a temporary file beside ``path``, fsync, then
    ``os.replace``: a reader sees the old file or the new one, never half of one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


# -- artifact verification ---------------------------------------------------------------------
class ArtifactError(ValueError):
    """A file does not match the SHA-256 its card records (corrupt, truncated or edited)."""


def sha256_file(path, chunk: int = 1 << 20) -> str:
    """The hex SHA-256 of a file's bytes."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def card_path(path) -> Path:
    """The JSON card beside an artifact (``agent-cpu.pt`` -> ``agent-cpu.json``)."""
    return Path(path).with_suffix(".json")


def read_card(path) -> dict | None:
    """The card of artifact ``path`` as a dict, None when it has none; a card that is not a
    JSON object raises a ValueError naming the card."""
    import json

    card = card_path(path)
    if not card.is_file():
        return None
    try:
        obj = json.loads(card.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{card}: the card of {Path(path).name} is not valid JSON ({e}); restore it "
                         f"(`git checkout -- {card}` for a shipped one) or delete it") from e
    if not isinstance(obj, dict):
        raise ValueError(f"{card}: the card of {Path(path).name} must be a JSON object, got {type(obj).__name__}")
    return obj


#: the folder of the artifacts shipped inside the package (autophoto/weights)
SHIPPED_DIR = Path(__file__).resolve().parent / "weights"


def is_shipped(path) -> bool:
    """Whether ``path`` is one of the package's shipped artifacts (a file in :data:`SHIPPED_DIR`)."""
    return Path(path).resolve().parent == SHIPPED_DIR


def verify_artifact(path, required: bool | None = None) -> dict | None:
    """Check ``path`` against the ``sha256`` of its card (see :func:`read_card`) and return the
    card. An artifact without a card, or whose card records no checksum, passes unless
    ``required`` (default: when it is shipped, see :func:`is_shipped`; their cards always hold
    one). A mismatch raises :class:`ArtifactError` naming the file and the command that
    regenerates it."""
    path = Path(path)
    required = is_shipped(path) if required is None else required
    card = read_card(path)
    want = None if card is None else card.get("sha256")
    if want is None:
        if required:
            raise ArtifactError(f"{path}: its card {card_path(path)} records no sha256, so the file cannot be "
                                "verified; restore both from git or regenerate them")
        return card
    got = sha256_file(path)
    if got != want:
        how = card.get("command") or "the recipe that made it"
        raise ArtifactError(
            f"{path} does not match its card {card_path(path).name}: SHA-256 {got[:16]}... instead of "
            f"{str(want)[:16]}... (corrupt, truncated or edited). Regenerate it with `{how}` (then ship it "
            f"again), or restore the shipped file with `git checkout -- {path}`")
    return card


def write_card(path, card: dict) -> Path:
    """Write the JSON card of artifact ``path`` atomically, with the artifact's ``sha256`` (so
    that :func:`verify_artifact` can check the file whenever it is loaded)."""
    import json

    card = {**card, "sha256": sha256_file(path)}
    return atomic_write(card_path(path), lambda f: f.write((json.dumps(card, indent=1, default=str) + "\n").encode()))
