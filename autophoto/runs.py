"""Run folders: one layer for what every long job does with its output (a leaf: it imports only
``_io``, ``errors``, ``versions`` and the standard library).

Aesthetic training, PPO, behaviour cloning and the evaluation checkpoints all go through it:

* :class:`RunDir` opens an output folder for a run. A folder that holds files autophoto did not
  make is refused, whatever the flags (:func:`check_own_folder`); the folder is marked as
  autophoto's (``.autophoto.json``) when the run prepares it. A folder that already holds a run is refused
  unless the caller continues it (``resume``, ``--resume``) or replaces it (``overwrite``,
  ``--overwrite``), with one message naming ``--resume``, ``--overwrite`` and ``--out``;
  ``overwrite`` deletes the old run's files first (:meth:`RunDir.prepare`).
* :meth:`RunDir.check_config` (and :func:`check_config` for a file that is not a folder's run)
  refuses to continue a run whose stored configuration differs in the keys that matter; the
  message lists each differing key, stored vs now (:func:`config_diff`).
* ``config.json`` and ``versions.json`` (:meth:`RunDir.write_config`) and the run's state JSON
  (:meth:`RunDir.write_state`, :func:`write_json`) are written atomically
  (:func:`autophoto._io.atomic_write`): a reader finds the old file or the new one.

What a run is made of differs by job, and the caller says it: ``marks`` (the files whose presence
means "a run is here"), ``resumable`` (those that let it continue) and ``owned`` (what
``overwrite`` deletes; shell patterns allowed, e.g. ``progress.part*.csv``).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from ._io import MARK_FILE, atomic_write, foreign_entries, is_marked, mark_folder, reclaim_stale
from .errors import InputError, RunConfigError, RunExistsError
from .versions import versions

CONFIG_FILE = "config.json"
VERSIONS_FILE = "versions.json"
#: how to go on when a folder already holds a run (every refusal says it)
RESUME_HINT = "pass --resume to continue it, --overwrite to replace it, or choose another --out"


# -- atomic JSON --------------------------------------------------------------------------------
def plain(obj):
    """``obj`` as plain JSON values (tuples become lists, paths and other objects strings)."""
    return json.loads(json.dumps(obj, default=str))


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; the parent folders are created."""
    data = text.encode("utf-8")
    return atomic_write(path, lambda f: f.write(data))


def write_json(path, obj, indent: int | None = 1) -> Path:
    """Write ``obj`` as JSON (``default=str``) to ``path`` atomically."""
    return write_text(path, json.dumps(obj, indent=indent, default=str))


# -- configurations -----------------------------------------------------------------------------
def config_diff(stored: Mapping, now: Mapping, keys: Iterable[str] | None = None,
                ignore: Iterable[str] = ()) -> list[tuple[str, object, object]]:
    """``[(key, stored value, value now)]`` for the ``keys`` (default: every key of either) whose
    JSON values differ; ``ignore`` names keys that may change (a larger step budget...). Where
    both hold an object (a nested config), its differing keys are listed in dotted form
    (``agent.total_steps``), and ``ignore`` may name them so too."""
    a, b = plain(dict(stored)), plain(dict(now))
    skip = set(ignore)
    names = list(keys) if keys is not None else sorted(set(a) | set(b))
    out = []
    for k in names:
        if k in skip or a.get(k) == b.get(k):
            continue
        if isinstance(a.get(k), dict) and isinstance(b.get(k), dict):
            sub = {s.partition(".")[2] for s in skip if s.startswith(f"{k}.")}
            out += [(f"{k}.{n}", x, y) for n, x, y in config_diff(a[k], b[k], ignore=sub)]
        else:
            out.append((k, a.get(k), b.get(k)))
    return out


def describe_diff(diff: Sequence[tuple[str, object, object]]) -> str:
    """``"lr: 0.001 stored, 0.002 now; seed: ..."``."""
    return "; ".join(f"{k}: {old!r} stored, {new!r} now" for k, old, new in diff)


def check_config(stored: Mapping, now: Mapping, keys: Iterable[str] | None = None, *, ignore: Iterable[str] = (),
                 where: str, made_with: str = "a different configuration",
                 hint: str = "use the same options, or choose another --out") -> None:
    """Raise :class:`~autophoto.errors.RunConfigError` (a CheckpointError and a ValueError),
    ``"WHERE was made with MADE_WITH (key: old stored, new now; ...); HINT"``, when ``stored``
    and ``now`` differ in ``keys`` (see :func:`config_diff`)."""
    diff = config_diff(stored, now, keys, ignore)
    if diff:
        raise RunConfigError(f"{where} was made with {made_with} ({describe_diff(diff)}); {hint}")


# -- whose folder it is -------------------------------------------------------------------------
def legacy_run(folder) -> bool:
    """Whether ``folder`` holds a run of an autophoto that did not mark its folders yet: its
    ``versions.json`` lists sessions of autophoto."""
    try:
        obj = json.loads((Path(folder) / VERSIONS_FILE).read_text(encoding="utf-8"))
        sessions = obj["sessions"]
        return bool(sessions) and all("autophoto" in s["versions"] for s in sessions)
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        return False


def owns_folder(folder) -> bool:
    """Whether autophoto may write into ``folder``: missing, empty (but for autophoto's own
    temporaries), marked as autophoto's (:func:`autophoto._io.mark_folder`), or a run of an earlier
    autophoto (:func:`legacy_run`)."""
    folder = Path(folder)
    if not folder.exists():
        return True
    return folder.is_dir() and (not foreign_entries(folder) or is_marked(folder) or legacy_run(folder))


def check_own_folder(folder, what: str = "run", flag: str = "--out") -> None:
    """Refuse (:class:`~autophoto.errors.RunExistsError`) a ``folder`` that holds files autophoto
    did not make: a run goes into a new or empty folder, or one autophoto made."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise RunExistsError(f"{flag} {folder} is a file, not a folder; give a folder for the {what}")
    if owns_folder(folder):
        return
    other = foreign_entries(folder)
    more = f" and {len(other) - 5} more" if len(other) > 5 else ""
    raise RunExistsError(
        f"{flag} {folder} holds files autophoto did not make ({', '.join(other[:5])}{more}); nothing in it was "
        f"touched. Give a new or empty folder for the {what} (autophoto marks the folders it makes with "
        f"{MARK_FILE})")


# -- run folders --------------------------------------------------------------------------------
class RunDir:
    """An output folder holding one run of ``config`` (a JSON-able dict).

    Opening it checks, and changes nothing: a folder where any of ``marks`` exists holds a run,
    which needs ``resume`` (continued when one of ``resumable`` exists, default ``marks``) or
    ``overwrite``, else :class:`~autophoto.errors.RunExistsError`; ``resume`` and ``overwrite``
    together are a ValueError; with ``must_resume``, ``resume`` without a run to continue is a
    RunExistsError (a long grid is not started by a misspelt --out). A folder that holds files
    autophoto did not make is refused (:func:`check_own_folder`). ``resuming`` says whether there is a run to continue. Then
    :meth:`prepare` creates and marks the folder, reclaims a killed run's temporaries and, for
    ``overwrite``, deletes the old run's ``owned`` files (default ``marks``)."""

    def __init__(self, path, config: Mapping | None = None, *, resume: bool = False, overwrite: bool = False,
                 marks: Sequence[str] = (CONFIG_FILE,), resumable: Sequence[str] | None = None,
                 owned: Sequence[str] | None = None, what: str = "training run", must_resume: bool = False):
        if resume and overwrite:
            raise InputError("give --resume (continue the run) or --overwrite (replace it), not both")
        self.path = Path(path)
        self.config = dict(config or {})
        self.what = what
        self.marks = tuple(marks)
        self.resumable = tuple(resumable) if resumable is not None else self.marks
        self.owned = tuple(owned) if owned is not None else self.marks
        check_own_folder(self.path, what)
        self.found = [self.path / m for m in self.marks if (self.path / m).exists()]
        self.resuming = bool(resume) and any((self.path / r).exists() for r in self.resumable)
        self.overwrite = bool(overwrite) and bool(self.found)
        if must_resume and resume and not self.resuming:
            why = "no such folder" if not self.path.exists() else f"no {' or '.join(self.resumable)} there"
            raise RunExistsError(f"--resume: {self.path} holds no {what} to continue ({why}); check --out, or "
                                 f"drop --resume to start a new {what}")
        if self.found and not (self.overwrite or self.resuming):
            names = ", ".join(f.relative_to(self.path).as_posix() for f in self.found)
            if resume:
                raise RunExistsError(
                    f"{self.path} holds a {what} ({names}) but no {' or '.join(self.resumable)} to resume from; "
                    "pass --overwrite (without --resume) to replace it, or choose another --out")
            raise RunExistsError(f"{self.path} already holds a {what} ({names}); {RESUME_HINT}")

    def old_files(self) -> list[Path]:
        """The existing files and folders of ``owned`` (what ``overwrite`` deletes)."""
        out: list[Path] = []
        for pattern in self.owned:
            hits = sorted(self.path.glob(pattern)) if any(c in pattern for c in "*?[") else [self.path / pattern]
            out += [p for p in hits if (p.exists() or p.is_symlink()) and p not in out]
        return out

    def prepare(self, reclaim: Sequence[str] = ()) -> RunDir:
        """Create the folder, reclaim the temporaries of killed runs in it (and in the ``reclaim``
        subfolders), and for ``overwrite`` delete the old run. Returns ``self``."""
        old = self.old_files() if self.overwrite else []
        check_own_folder(self.path, self.what)  # nothing of the user's arrived since the run was opened
        mark_folder(self.path, self.what)
        for folder in (self.path, *(self.path / r for r in reclaim)):
            reclaim_stale(folder)
        for p in old:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink(missing_ok=True)
        return self

    # -- the configuration ---------------------------------------------------------------------
    def stored_config(self) -> dict | None:
        """The run's ``config.json`` (None when it has none); a corrupt one is a RunConfigError."""
        path = self.path / CONFIG_FILE
        if not path.is_file():
            return None
        try:
            obj = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise RunConfigError(f"{path} is corrupt ({e}); delete it, or pass --overwrite to start over") from None
        if not isinstance(obj, dict):
            raise RunConfigError(f"{path} does not hold a configuration object; pass --overwrite to start over")
        return obj

    def check_config(self, stored: Mapping | None = None, keys: Iterable[str] | None = None, *,
                     ignore: Iterable[str] = (), where: str | None = None,
                     made_with: str = "a different configuration", hint: str | None = None) -> None:
        """When continuing a run, refuse a ``stored`` configuration (default: ``config.json``)
        that differs from this run's in ``keys`` (default: all, less ``ignore``); see
        :func:`check_config`. Nothing stored: nothing to check."""
        if not self.resuming:
            return
        stored = self.stored_config() if stored is None else stored
        if stored is None:
            return
        check_config(stored, self.config, keys, ignore=ignore, where=where or f"the {self.what} in {self.path}",
                     made_with=made_with,
                     hint=hint or "use the same options, pass --overwrite to replace it, or choose another --out")

    def write_config(self, config: Mapping | None = None) -> Path:
        """Write ``config.json`` (this run's configuration) and add this session's software to
        ``versions.json`` (``{"sessions": [{"resumed", "versions"}, ...]}``), atomically."""
        path = write_json(self.path / CONFIG_FILE, self.config if config is None else dict(config))
        vpath = self.path / VERSIONS_FILE
        sessions = []
        if vpath.is_file():
            try:
                sessions = list(json.loads(vpath.read_text(encoding="utf-8")).get("sessions", []))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError, TypeError):
                sessions = []  # a damaged record of earlier sessions is not worth refusing a run
        sessions.append({"resumed": self.resuming, "versions": versions()})
        write_json(vpath, {"sessions": sessions})
        return path

    # -- state ---------------------------------------------------------------------------------
    def write_state(self, state: Mapping, name: str = "state.json") -> Path:
        """Write the run's state JSON (``name`` relative to the folder) atomically."""
        return write_json(self.path / name, dict(state))

    def read_state(self, name: str = "state.json") -> dict:
        """The run's state JSON; FileNotFoundError, or ValueError for one that is not JSON."""
        path = self.path / name
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise InputError(f"{path} is not valid JSON ({e})") from None

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r}, resuming={self.resuming}, overwrite={self.overwrite})"


__all__ = ["RunDir", "config_diff", "describe_diff", "check_config", "write_json", "write_text", "plain",
           "CONFIG_FILE", "VERSIONS_FILE", "RESUME_HINT",
           "check_own_folder", "owns_folder", "legacy_run", "RunExistsError", "RunConfigError"]
