"""Atomic file writes shared by every layer (checkpoints, cards, HTML, data files)."""

from __future__ import annotations

import functools
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

from .errors import ArtifactError, InputError, MissingFileError  # noqa: F401 - re-exported


def atomic_write(path, write, before_replace=None) -> Path:
    """``write(binary file object)`` into a temporary file beside ``path``, fsync, then
    ``os.replace``: a reader sees the old file or the new one, never half of one.
    ``before_replace(temporary path)``: called once the file is complete, before the rename (a
    card written from the new file's checksum, see :func:`autophoto.cards.ship`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = temp_file(path)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; give the usual permissions
        if before_replace is not None:
            before_replace(tmp)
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


def read_json(path, what: str = "JSON file"):
    """The JSON of ``path``, with a clear error naming the file (and the line and column of a
    syntax error): ``what`` says what the file should have been."""
    import json

    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path} is a folder, not a {what}")
    if not path.is_file():
        raise MissingFileError(f"{path}: no such {what}")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: not valid JSON ({e.msg} at line {e.lineno}, column {e.colno}); "
                         f"is it a {what}?") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file; is it a {what}?") from None


def load_card(card) -> dict:
    """The JSON object in card file ``card``, untyped (:func:`autophoto.cards.read_card` reads it
    typed and in the current schema); :class:`InputError` naming the file otherwise."""
    obj = read_json(card, "JSON card")
    if not isinstance(obj, dict):
        raise InputError(f"{card}: a card must be a JSON object, got {type(obj).__name__}")
    return obj


# -- gzipped JSON results (shipped tables) --------------------------------------------------------
#: the most a gzipped JSON file may inflate to before it is refused (a shipped Table II is ~9 MB)
MAX_JSON_GZ_BYTES = 256 * 2**20


def gzip_text(text: str) -> bytes:
    """``text`` (UTF-8) gzipped with reproducible bytes (no mtime)."""
    import gzip

    return gzip.compress(text.encode("utf-8"), compresslevel=9, mtime=0)


def write_json_gz(path, text: str) -> Path:
    """Write JSON ``text`` gzipped to ``path`` atomically, with reproducible bytes (no mtime)."""
    data = gzip_text(text)
    return atomic_write(path, lambda f: f.write(data))


def read_json_gz(path, max_bytes: int | None = None):
    """The JSON in gzipped file ``path``, refused (``ValueError``) past ``max_bytes`` inflated
    (default :data:`MAX_JSON_GZ_BYTES`) or when it is not gzipped UTF-8 JSON; a missing file
    raises ``FileNotFoundError``."""
    import gzip
    import json
    import zlib

    path = Path(path)
    limit = MAX_JSON_GZ_BYTES if max_bytes is None else int(max_bytes)
    try:
        with gzip.open(path, "rb") as f:
            raw = f.read(limit + 1)
        if len(raw) > limit:
            raise InputError(f"{path} inflates past {limit >> 20} MiB: not a results file we read")
        return json.loads(raw.decode("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, OSError, EOFError, zlib.error) as e:
        if isinstance(e, FileNotFoundError):
            raise MissingFileError(f"{path}: no such results file") from None
        why = f"corrupt compressed data: {e}" if isinstance(e, zlib.error) else f"{type(e).__name__}: {e}"
        raise InputError(f"{path} is not a readable results file ({why})") from None


# -- what autophoto owns: marked temporaries and marked folders --------------------------------
# autophoto deletes, moves or rewrites only what it made and marked as its own:
# * every temporary it makes is named ``.autophoto-KIND-HOST-PID-START-TOKEN.TARGET`` (KIND: tmp,
#   staging, building, old; HOST: a hash of the host name; PID and START: the writer's process id
#   and the start time of that process in centiseconds; TARGET: the name of the file or folder it
#   becomes), and a temporary folder also holds an owner record (:data:`MARK_FILE`) saying the same;
# * every folder it makes as a whole (a run, a capture set, a data set, a bank cache, a reproduce
#   root) holds :data:`MARK_FILE`, ``{"made_by": "autophoto", "what": ...}``.
# :func:`reclaim_stale` deletes only marked temporaries whose writer is gone (a live pid whose start
# time differs is another process: the pid was reused); another host's are never touched.
TEMP_PREFIX = ".autophoto-"
MARK_FILE = ".autophoto.json"
MADE_BY = "autophoto"
TEMP_KINDS = ("tmp", "staging", "building", "old")
_TARGET_MAX = 120  # characters of the target's name kept in a temporary's name
_TEMP = re.compile(r"^\.autophoto-(?P<kind>tmp|staging|building|old)-(?P<host>[0-9a-f]{8})-(?P<pid>\d{1,10})-"
                   r"(?P<start>\d{1,16})-(?P<token>[A-Za-z0-9_]{1,32})\.(?P<target>.+)$")


@functools.cache
def host_id() -> str:
    """The 8 hex digits that stand for this machine in a temporary's name."""
    import hashlib
    import socket

    return hashlib.sha256(socket.gethostname().encode("utf-8", "replace")).hexdigest()[:8]


def process_start(pid: int) -> int | None:
    """The start time of process ``pid`` in centiseconds since the epoch (None: no such process)."""
    import psutil

    try:
        return int(round(psutil.Process(int(pid)).create_time() * 100))
    except (psutil.NoSuchProcess, psutil.ZombieProcess, ValueError, OverflowError):
        return None
    except psutil.AccessDenied:  # another user's live process: its start time is still readable on Linux
        return -1


@functools.cache
def _own_start(pid: int) -> int:
    return process_start(pid) or 0


def owner() -> dict:
    """This process as the owner of what it writes: ``{"host", "pid", "start"}``."""
    pid = os.getpid()
    return {"host": host_id(), "pid": pid, "start": _own_start(pid)}


def owner_alive(host: str, pid: int, start: int) -> bool:
    """Whether the process that wrote a temporary may still be writing it: True for another host's
    (we cannot tell), else whether process ``pid`` exists and started at ``start`` (a pid reused by
    another process counts as gone)."""
    if host != host_id():
        return True
    now = process_start(pid)
    if now is None:
        return False
    return now == -1 or abs(now - int(start)) <= 2


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine."""
    return process_start(pid) is not None


def temp_name(kind: str, target: str) -> str:
    """A fresh marked temporary name for ``target`` (a file or folder name), see :func:`parse_temp`."""
    import secrets

    if kind not in TEMP_KINDS:
        raise ValueError(f"unknown temporary kind {kind!r}; known: {', '.join(TEMP_KINDS)}")
    o = owner()
    return f"{TEMP_PREFIX}{kind}-{o['host']}-{o['pid']}-{o['start']}-{secrets.token_hex(4)}.{target[:_TARGET_MAX]}"


def parse_temp(name: str) -> dict | None:
    """``{"kind", "host", "pid", "start", "target"}`` of a marked temporary's name, else None."""
    m = _TEMP.match(name)
    if m is None:
        return None
    return {"kind": m["kind"], "host": m["host"], "pid": int(m["pid"]), "start": int(m["start"]),
            "target": m["target"]}


def temp_file(path, kind: str = "tmp"):
    """``(fd, tmp path)``: a new marked temporary file beside ``path`` (``tempfile.mkstemp``), whose
    name ends in ``path``'s name (so its suffix is the same)."""
    path = Path(path)
    o = owner()
    fd, tmp = tempfile.mkstemp(prefix=f"{TEMP_PREFIX}{kind}-{o['host']}-{o['pid']}-{o['start']}-",
                               suffix=f".{path.name[:_TARGET_MAX]}", dir=path.parent)
    return fd, Path(tmp)


def mark_record(what: str, **extra) -> dict:
    """The JSON of :data:`MARK_FILE`: who made the folder, for what, when, by which process."""
    from . import __version__

    return {"made_by": MADE_BY, "what": what, "version": __version__,
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), **owner(), **extra}


def mark_folder(folder, what: str) -> Path:
    """Mark ``folder`` (created if missing) as one autophoto made, unless it is marked already."""
    import json

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    mark = folder / MARK_FILE
    if not mark.is_file():
        data = (json.dumps(mark_record(what), indent=1) + "\n").encode()
        atomic_write(mark, lambda f: f.write(data))
    return folder


def read_mark(folder) -> dict | None:
    """The mark of ``folder`` (see :func:`mark_folder`), None when it has none or a foreign one."""
    import json

    try:
        obj = json.loads((Path(folder) / MARK_FILE).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return obj if isinstance(obj, dict) and obj.get("made_by") == MADE_BY else None


def is_marked(folder) -> bool:
    """Whether ``folder`` holds autophoto's mark."""
    return read_mark(folder) is not None


def foreign_entries(folder) -> list[str]:
    """The names in ``folder`` that are neither its mark nor one of autophoto's temporaries."""
    try:
        names = sorted(os.listdir(folder))
    except (FileNotFoundError, NotADirectoryError):
        return []
    return [n for n in names if n != MARK_FILE and parse_temp(n) is None]


def make_temp_dir(parent, kind: str, target: str, what: str) -> Path:
    """A new marked temporary folder in ``parent`` that will become ``parent/target`` (``what`` it
    is goes into its owner record)."""
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    folder = parent / temp_name(kind, target)
    folder.mkdir()
    mark_folder(folder, what)
    return folder


def swap_in(stage, dest) -> None:
    """Replace folder ``dest`` by folder ``stage`` in two renames (the old one renamed to a marked
    temporary, then deleted): a reader finds the old complete folder or the new one. ``dest``, if
    it exists, must be autophoto's (marked); a foreign one is refused, nothing moved."""
    stage, dest = Path(stage), Path(dest)
    if not dest.exists() or (dest.is_dir() and not os.listdir(dest)):
        os.replace(stage, dest)  # a rename onto an empty folder replaces it
        return
    if not dest.is_dir() or not is_marked(dest):
        raise InputError(f"{dest} is not a folder autophoto made, so it is not replaced; choose another path")
    old = dest.parent / temp_name("old", dest.name)
    os.replace(dest, old)
    os.replace(stage, dest)
    shutil.rmtree(old, ignore_errors=True)


def reclaim_stale(folder, target: str | None = None) -> list[Path]:
    """Delete what killed autophoto processes left in ``folder``: the marked temporaries (see
    :func:`parse_temp`) whose writer is gone; a temporary folder only when its owner record is
    autophoto's and (but for an ``old`` one, a renamed finished folder) names the same writer.
    ``target``: only the temporaries of that file or folder name (what a run may clean in a folder
    that is not its own). Nothing else is ever touched. Returns the removed paths."""
    folder = Path(folder)
    try:
        entries = list(os.scandir(folder))
    except (FileNotFoundError, NotADirectoryError, PermissionError):
        return []
    removed = []
    for e in entries:
        t = parse_temp(e.name)
        if t is None or (target is not None and t["target"] != target[:_TARGET_MAX]):
            continue
        if owner_alive(t["host"], t["pid"], t["start"]):
            continue
        try:
            is_dir = e.is_dir(follow_symlinks=False)
        except OSError:
            continue
        if is_dir:
            mark = read_mark(e.path)
            if mark is None or (t["kind"] != "old" and (mark.get("host"), mark.get("pid"), mark.get("start"))
                                != (t["host"], t["pid"], t["start"])):
                continue
            shutil.rmtree(e.path, ignore_errors=True)
        else:
            Path(e.path).unlink(missing_ok=True)
        removed.append(Path(e.path))
    return removed
