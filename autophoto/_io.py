"""Atomic file writes shared by every layer (checkpoints, cards, HTML, data files)."""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import time
from pathlib import Path

from .errors import ArtifactError  # noqa: F401 - re-exported
from .paths import WEIGHTS_DIR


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


def read_json(path, what: str = "JSON file"):
    """The JSON of ``path``, with a clear error naming the file (and the line and column of a
    syntax error): ``what`` says what the file should have been."""
    import json

    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path} is a folder, not a {what}")
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such {what}")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON ({e.msg} at line {e.lineno}, column {e.colno}); "
                         f"is it a {what}?") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text file; is it a {what}?") from None


def load_card(card) -> dict:
    """A JSON card (the file itself): a JSON object, or a ValueError naming the file."""
    obj = read_json(card, "JSON card")
    if not isinstance(obj, dict):
        raise ValueError(f"{card}: a card must be a JSON object, got {type(obj).__name__}")
    return obj


def read_card(path) -> dict | None:
    """The card of artifact ``path`` (see :func:`card_path`) as a dict, None when it has none."""
    card = card_path(path)
    return load_card(card) if card.is_file() else None


#: the folder of the artifacts shipped inside the package (autophoto/weights)
SHIPPED_DIR = WEIGHTS_DIR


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


# -- gzipped JSON results (shipped tables) --------------------------------------------------------
#: the most a gzipped JSON file may inflate to before it is refused (a shipped Table II is ~9 MB)
MAX_JSON_GZ_BYTES = 256 * 2**20


def write_json_gz(path, text: str) -> Path:
    """Write JSON ``text`` gzipped to ``path`` atomically, with reproducible bytes (no mtime)."""
    import gzip

    data = gzip.compress(text.encode("utf-8"), compresslevel=9, mtime=0)
    return atomic_write(path, lambda f: f.write(data))


def read_json_gz(path, max_bytes: int | None = None):
    """The JSON in gzipped file ``path``, refused (``ValueError``) past ``max_bytes`` inflated
    (default :data:`MAX_JSON_GZ_BYTES`) or when it is not gzipped UTF-8 JSON; a missing file
    raises ``FileNotFoundError``."""
    import gzip
    import json

    path = Path(path)
    limit = MAX_JSON_GZ_BYTES if max_bytes is None else int(max_bytes)
    try:
        with gzip.open(path, "rb") as f:
            raw = f.read(limit + 1)
        if len(raw) > limit:
            raise ValueError(f"{path} inflates past {limit >> 20} MiB: not a results file we read")
        return json.loads(raw.decode("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, OSError, EOFError) as e:
        if isinstance(e, FileNotFoundError):
            raise
        raise ValueError(f"{path} is not a readable results file ({type(e).__name__}: {e})") from None


def ship_results(text: str, dest, card: dict) -> Path:
    """Ship a results table: JSON ``text`` gzipped into ``dest`` (``weights/NAME.gz``) and its
    card ``NAME.json`` (``card``: command, config, seed, data, metrics, versions; the SHA-256 is
    added), both atomically. :func:`load_shipped_results` reads it back, verified."""
    dest = Path(dest)
    if dest.suffix != ".gz":
        raise ValueError(f"{dest}: a shipped results file ends in .gz (its card is {dest.stem}.json)")
    write_json_gz(dest, text)
    write_card(dest, {"artifact": dest.name, **card})
    return dest


def load_results_file(path=None, shipped=None):
    """``(results, path)``: those of shipped file ``shipped`` (checked against its card first)
    when ``path`` is None, else those at ``path`` (gzipped when it ends in ``.gz``, else JSON);
    ``(None, path)`` where the file is not there."""
    if path is None:
        return load_shipped_results(shipped), Path(shipped)
    path = Path(path)
    if not path.is_file():
        return None, path
    return (read_json_gz(path) if path.suffix == ".gz" else read_json(path, "results file")), path


def load_shipped_results(path, kind: str | None = None):
    """The results of shipped file ``path`` (see :func:`ship_results`), checked against its
    card's SHA-256 first; None where the file is not there. ``kind``: the ``kind`` field the
    results must hold (a different file is refused, naming what it is)."""
    path = Path(path)
    if not path.is_file():
        return None
    verify_artifact(path, required=True)
    res = read_json_gz(path)
    if kind is not None and (not isinstance(res, dict) or res.get("kind") != kind):
        got = res.get("kind") if isinstance(res, dict) else type(res).__name__
        raise ValueError(f"{path} holds {got!r} results, not {kind!r}")
    return res


# -- leftovers of killed runs ------------------------------------------------------------------
# Tagged with the writer's process id: the '.NAME.building-PID' and '.NAME.old-PID' folders of
# the synthetic sets (aesthetics.datagen), '.NAME.staging-PID' of a capture, '.NAME.tmp-PID' of
# older text writes. Untagged: tempfile.mkstemp's '.NAME.XXXXXXXX.tmp' (and '.tmp.npz') of
# atomic_write (cards, checkpoints, view banks, results).
_TAGGED = re.compile(r"^\..+\.(building|old|staging|tmp)-(\d+)$")
_UNTAGGED = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp(\.npz)?$")
STALE_AFTER_S = 3600.0  # an untagged temporary file this old has no writer left


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine (``os.kill(pid, 0)``)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    except (OverflowError, ValueError):
        return False
    return True


def reclaim_stale(folder, max_age_s: float = STALE_AFTER_S) -> list[Path]:
    """Delete what killed runs left in ``folder``: the PID-tagged temporary files and folders
    whose process is gone (tagged files also once older than ``max_age_s``), and untagged
    temporary files older than ``max_age_s``. Only those names are touched; a live run's
    temporaries stay. Returns the removed paths (a missing folder: none)."""
    folder = Path(folder)
    try:
        entries = list(os.scandir(folder))
    except (FileNotFoundError, NotADirectoryError):
        return []
    now, removed = time.time(), []
    for e in entries:
        tagged, untagged = _TAGGED.match(e.name), _UNTAGGED.match(e.name)
        if not (tagged or untagged):
            continue
        try:
            is_dir = e.is_dir(follow_symlinks=False)
            old = now - e.stat(follow_symlinks=False).st_mtime > max_age_s
        except FileNotFoundError:
            continue
        gone = bool(tagged) and not pid_alive(int(tagged.group(2)))
        if not (gone or (old and not is_dir)):
            continue
        if is_dir:
            shutil.rmtree(e.path, ignore_errors=True)
        else:
            Path(e.path).unlink(missing_ok=True)
        removed.append(Path(e.path))
    return removed
