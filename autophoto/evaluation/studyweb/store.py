"""The web study's database: one SQLite file in WAL mode, its photographs in a folder beside it.

Tables:

* ``meta``: what the study was made from and with (the results file's SHA-256 and path, the
  methods, ``photos`` per method, the sampling ``seed``, ``photo_size``, the number of sentinels, the schema version). A database is never silently
  re-made: opening one with another results file or other settings is refused, naming each
  difference (:func:`prepare_study`).
* ``pairs``: the study's (initial, captured) pairs, chosen by
  :func:`autophoto.evaluation.study.pairs_from_records` (the simulated study's pairs), with the
  file names of their two photographs; ``images``: what each photograph shows (scene and pose).
* ``participants``: a random session token, the participant's plan (its pairs and three
  sentinels in a random order, each pair's left/right placement at random), ``kind`` ('person',
  or 'simulated' for the panel participants of ``autophoto study simulate``), which item was
  last shown, when, and, once every item is answered, ``completed_at`` and the completion
  ``code`` shown on the last page (random, unique, unrelated to the session token).
* ``links``: the photograph URLs a participant is shown, ``/img/<name>`` (random names, one per
  side of each item of each plan) and the photograph each serves. Every item of a plan has an
  id and two image URLs of the same random form, a sentinel's two sides two distinct URLs of one
  photograph: what a page or the API shows does not tell a sentinel from a pair (which items are
  sentinels is known to the server and the analysis only).
* ``judgements``: one row per answer: participant, position in the plan, item, kind (pair or
  sentinel), pair, placement, answer, score, time, the response time the page measured and the
  one the server saw. ``UNIQUE(participant, position)``: an item is answered once.

Every answer is written in its own transaction (``BEGIN IMMEDIATE``; ``synchronous=FULL``)
before the reply that carries the next pair is sent, so a server killed at any moment loses
nothing that a participant was told was saved. The photograph files are named by a hash of what
they show (scene, pose, size); participants only see their links. The database and its
``-wal`` / ``-shm`` files are readable by their owner only (mode 0600).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import secrets
import sqlite3
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from ..._io import temp_name
from ...constants import STUDY_SENTINELS
from ...errors import InputError, MissingFileError, StudyError  # noqa: F401 - StudyError re-exported
from ..study import ANSWERS, judgement_score, pairs_from_records, study_items

SCHEMA_VERSION = 2
#: Schemas :func:`read_meta` reads (``study analyze``); serving and simulating need :data:`SCHEMA_VERSION`.
READABLE_SCHEMAS = (1, 2)
#: Pairs per method at most (``--photos``): a participant judges every pair of the study.
MAX_PHOTOS = 1000
#: Photograph side in pixels (``--photo-size``).
MIN_PHOTO_SIZE, MAX_PHOTO_SIZE = 16, 2048
#: Participants one study takes at most (each a row and a plan: bounded even if someone scripts the start page).
MAX_PARTICIPANTS = 10_000
#: The size of a session token in the URL and cookie: ``secrets.token_urlsafe(TOKEN_BYTES)``.
TOKEN_BYTES = 18
TOKEN_RE = re.compile(r"[A-Za-z0-9_-]{16,64}")
#: An item id: ``secrets.token_hex(ITEM_BYTES)``, the same form for a pair and a sentinel.
ITEM_BYTES = 8
ITEM_RE = re.compile(r"[0-9a-f]{16}")
#: A photograph's file name and the name of a link to it (``/img/<name>``): 20 hex digits.
IMAGE_RE = re.compile(r"[0-9a-f]{20}\.png")
#: Completion codes: :data:`CODE_LENGTH` characters of an alphabet without look-alikes (no 0/O, 1/I/L).
CODE_ALPHABET = "ABCDEFGHJKMNPQRSTUVWXYZ23456789"
CODE_LENGTH = 8
#: Mode of the database and its -wal / -shm / -journal files: the owner's only.
DB_MODE = 0o600
DB_SIDECARS = ("-wal", "-shm", "-journal")
#: The settings a database is made with and checked against when it is opened again.
SETTINGS = ("results_sha256", "methods", "photos", "seed", "photo_size", "n_sentinels")
DEFAULTS = {"methods": ["autophoto"], "photos": 64, "seed": 0, "photo_size": 512}
PLACEMENTS = ("captured-left", "captured-right", "initial-both", "captured-both")

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE images (name TEXT PRIMARY KEY, scene TEXT NOT NULL, pose TEXT NOT NULL);
CREATE TABLE pairs (
    id INTEGER PRIMARY KEY, method TEXT NOT NULL, scene TEXT NOT NULL,
    start_pose TEXT NOT NULL, final_pose TEXT NOT NULL,
    initial_image TEXT NOT NULL REFERENCES images(name), captured_image TEXT NOT NULL REFERENCES images(name));
CREATE TABLE participants (
    id INTEGER PRIMARY KEY, token TEXT NOT NULL UNIQUE, kind TEXT NOT NULL, note TEXT,
    created_at TEXT NOT NULL, plan TEXT NOT NULL, shown_position INTEGER, shown_at REAL,
    completed_at TEXT, code TEXT UNIQUE);
CREATE TABLE links (
    name TEXT PRIMARY KEY, participant INTEGER NOT NULL REFERENCES participants(id),
    image TEXT NOT NULL REFERENCES images(name));
CREATE TABLE judgements (
    id INTEGER PRIMARY KEY, participant INTEGER NOT NULL REFERENCES participants(id),
    position INTEGER NOT NULL, item TEXT NOT NULL, kind TEXT NOT NULL CHECK (kind IN ('pair', 'sentinel')),
    pair INTEGER NOT NULL REFERENCES pairs(id), method TEXT NOT NULL,
    placement TEXT NOT NULL, answer TEXT NOT NULL CHECK (answer IN ('left', 'right', 'tie')),
    score REAL, answered_at TEXT NOT NULL, response_ms INTEGER, server_ms INTEGER,
    UNIQUE (participant, position));
"""


def images_dir(db) -> Path:
    """The folder of a database's photographs: ``study.sqlite`` -> ``study.images/``."""
    db = Path(db)
    return db.with_name(f"{db.stem}.images")


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def connect(db, readonly: bool = False) -> sqlite3.Connection:
    """A connection to the study database: autocommit (each write in an explicit transaction),
    ``busy_timeout`` 10 s, ``synchronous=FULL`` (``query_only`` with ``readonly``), foreign keys on;
    rows as ``sqlite3.Row``."""
    con = sqlite3.connect(str(db), timeout=10, isolation_level=None, check_same_thread=False)
    con.row_factory = sqlite3.Row
    con.execute("PRAGMA busy_timeout = 10000")
    con.execute("PRAGMA foreign_keys = ON")
    con.execute("PRAGMA query_only = ON" if readonly else "PRAGMA synchronous = FULL")
    return con


def normalize_code(code: str) -> str:
    """A completion code as stored: upper case, without spaces or dashes (``abcd-efgh`` -> ``ABCDEFGH``)."""
    return re.sub(r"[\s-]+", "", str(code)).upper()


def new_code() -> str:
    return "".join(secrets.choice(CODE_ALPHABET) for _ in range(CODE_LENGTH))


def make_private(db) -> None:
    """Make the database and its -wal / -shm / -journal files the owner's only (:data:`DB_MODE`),
    where they are readable by others (a file of another owner is left as it is)."""
    for extra in ("",) + DB_SIDECARS:
        path = Path(f"{db}{extra}")
        try:
            if path.stat().st_mode & 0o077:
                os.chmod(path, DB_MODE)
        except OSError:
            pass


def read_meta(db) -> dict:
    """The ``meta`` table of a study database as ``{key: value}``, or a ValueError naming the file
    (schemas :data:`READABLE_SCHEMAS`)."""
    db = Path(db)
    if not db.is_file():
        raise MissingFileError(f"{db}: no study database there; make one with `autophoto study serve --results "
                                f"T2.json --db {db}` (or `autophoto study simulate --results ...`)")
    try:
        con = connect(db, readonly=True)
        try:
            rows = con.execute("SELECT key, value FROM meta").fetchall()
        finally:
            con.close()
    except sqlite3.DatabaseError as e:
        raise InputError(f"{db}: not a study database ({e}); give a file made by `autophoto study serve`") from None
    meta = {r["key"]: json.loads(r["value"]) for r in rows}
    if meta.get("schema") not in READABLE_SCHEMAS:
        raise InputError(f"{db}: study database schema {meta.get('schema')!r}, this autophoto reads "
                         f"{', '.join(map(str, READABLE_SCHEMAS))}; give a file made by `autophoto study serve`")
    return meta


def check_renderable(db, meta: Mapping) -> None:
    """A ValueError unless the study's photographs are of the homes autophoto builds now (a study
    of an earlier version may record the looks it was rendered in: :func:`autophoto.env.settings.stored`)."""
    from ...env.config import RETIRED
    from ...env.settings import stored

    stored({k: meta[k] for k in RETIRED if k in meta}, str(db))


def check_servable(db, meta: Mapping) -> None:
    """A ValueError unless the database has the schema this autophoto serves (:data:`SCHEMA_VERSION`)
    and photographs it can render again (:func:`check_renderable`)."""
    check_renderable(db, meta)
    if meta.get("schema") != SCHEMA_VERSION:
        raise InputError(f"{db}: study database schema {meta.get('schema')!r}: `autophoto study analyze` reads it, "
                         f"but serving it needs schema {SCHEMA_VERSION} (its pages would let the sentinels be told "
                         "from the pairs); give another --db for new participants")


# ------------------------------------------------------------------------------ making a study
def image_name(scene: str, pose: Sequence, size: int) -> str:
    """The file name of a photograph: a hash of what it shows (says nothing of its role)."""
    text = json.dumps([str(scene), [float(pose[0]), float(pose[1]), int(pose[2])], int(size)])
    return hashlib.sha256(text.encode()).hexdigest()[:20] + ".png"


def _pose_list(p) -> list:
    return [float(p.x), float(p.y), int(p.yaw_deg)]


def study_pairs(results: Mapping, methods: Sequence[str], photos: int, seed: int) -> list[dict]:
    """The study's pairs, method after method: ``photos`` of each method's episodes chosen as the
    simulated study chooses them (:func:`~autophoto.evaluation.study.pairs_from_records`)."""
    out = []
    for m in methods:
        for key, a, b in pairs_from_records(results["episodes"][m], n=int(photos), seed=int(seed)):
            out.append({"method": m, "scene": f"{key[0]}/{key[1]}", "start_pose": _pose_list(a),
                        "final_pose": _pose_list(b)})
    return out


def _sha256_file(path) -> str:
    from ..._io import sha256_file

    return sha256_file(path)


def _render_images(wanted: Mapping[str, tuple[str, list]], folder: Path, size: int,
                   progress: Callable[[str], None] | None) -> int:
    """Render each ``{name: (scene, pose)}`` not yet in ``folder`` as a PNG (atomic writes);
    returns how many were rendered."""
    import cv2

    from ..._io import atomic_write
    from ...world.render import Renderer
    from ...world.scenes import make_scene

    missing = {n: sp for n, sp in wanted.items() if not (folder / n).is_file()}
    if not missing:
        return 0
    if progress:
        progress(f"rendering {len(missing)} photographs at {size}x{size} into {folder}")
    folder.mkdir(parents=True, exist_ok=True)
    by_scene: dict[str, list] = {}
    for n, (scene, pose) in missing.items():
        by_scene.setdefault(scene, []).append((n, pose))
    for scene, items in by_scene.items():
        fam, _, s = scene.partition("/")
        with Renderer(make_scene(fam, int(s)), int(size), int(size)) as r:
            for n, pose in items:
                rgb = r.render_rgb(tuple(pose))
                ok, png = cv2.imencode(".png", np.ascontiguousarray(rgb[..., ::-1]))
                if not ok:
                    raise RuntimeError(f"OpenCV could not encode {folder / n} as PNG")
                data = png.tobytes()
                atomic_write(folder / n, lambda f, d=data: f.write(d))
    return len(missing)


def _differences(stored: Mapping, now: Mapping) -> list[str]:
    return [f"{k}: {stored.get(k)!r} stored, {now[k]!r} now" for k in SETTINGS
            if k in now and now[k] is not None and stored.get(k) != now[k]]


def prepare_study(db, results: Mapping | None = None, results_path=None, *, methods: Sequence[str] | None = None,
                  photos: int | None = None, seed: int | None = None, photo_size: int | None = None,
                  progress: Callable[[str], None] | None = print) -> dict:
    """Open the study database ``db``, making it first when it does not exist; returns its meta.

    Making one needs ``results`` (an ``autophoto evaluate --json`` dict, already checked) and
    ``results_path`` (recorded with its SHA-256): the pairs are chosen, their photographs rendered
    once at ``photo_size`` into :func:`images_dir`, and the database written under a
    temporary name and renamed into place. An existing database is opened when every setting given
    (the results file, methods, photos, seed, photo size) matches the stored one, and refused
    otherwise, naming each difference; a photograph missing from its folder is rendered again.
    Options left None take the stored value (or, for a new study, :data:`DEFAULTS`).
    """
    db = Path(db)
    now = {"results_sha256": _sha256_file(results_path) if results_path is not None else None,
           "methods": list(methods) if methods is not None else None, "photos": photos, "seed": seed,
           "photo_size": photo_size}
    if db.exists():
        meta = read_meta(db)
        check_servable(db, meta)
        make_private(db)
        diff = _differences(meta, now)
        if diff:
            raise InputError(f"{db} holds a study made from {meta.get('results')} with other settings ("
                             + "; ".join(diff) + "): it is never overwritten. Serve it with the same --results "
                             "and options (or none: the stored ones are used), or choose another --db")
        _render_images(_wanted_images(db), images_dir(db), meta["photo_size"], progress)
        return meta
    if results is None or results_path is None:
        raise MissingFileError(f"{db}: no study database there; give --results T2.json (an `autophoto evaluate "
                                "--json` file) to make one")
    cfg = {k: (now[k] if now[k] is not None else DEFAULTS[k]) for k in DEFAULTS}
    pairs = study_pairs(results, cfg["methods"], cfg["photos"], cfg["seed"])
    size = int(cfg["photo_size"])
    wanted = {}
    for p in pairs:
        for role in ("start_pose", "final_pose"):
            n = image_name(p["scene"], p[role], size)
            wanted[n] = (p["scene"], p[role])
            p["initial_image" if role == "start_pose" else "captured_image"] = n
    _render_images(wanted, images_dir(db), size, progress)
    meta = {"schema": SCHEMA_VERSION, "results": str(Path(results_path).resolve()),
            "results_sha256": now["results_sha256"], "methods": cfg["methods"], "photos": int(cfg["photos"]),
            "seed": int(cfg["seed"]), "photo_size": size, "n_sentinels": STUDY_SENTINELS,
            "n_pairs": len(pairs), "created_at": _now(), "autophoto": _version()}
    _write_new_db(db, meta, pairs, wanted)
    if progress:
        progress(f"made {db}: {len(pairs)} pairs ({', '.join(cfg['methods'])}) + {STUDY_SENTINELS} sentinels "
                 f"per participant")
    return meta


def _version() -> str:
    from ... import __version__

    return __version__


def _wanted_images(db) -> dict:
    con = connect(db, readonly=True)
    try:
        return {r["name"]: (r["scene"], json.loads(r["pose"])) for r in con.execute("SELECT * FROM images")}
    finally:
        con.close()


def _write_new_db(db: Path, meta: Mapping, pairs: Sequence[Mapping], images: Mapping) -> None:
    """Write the new database under a temporary name beside ``db``, then rename it into place
    (a killed run leaves no half-made study; an existing file is never replaced)."""
    db.parent.mkdir(parents=True, exist_ok=True)
    tmp = db.with_name(temp_name("tmp", db.name))  # a marked temporary: a killed run's is reclaimable
    try:
        # made empty with the owner's mode first: SQLite opens it as a new database and gives its
        # -wal / -shm / -journal files the mode of the database file (the rename keeps it)
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, DB_MODE))
        os.chmod(tmp, DB_MODE)
        con = sqlite3.connect(str(tmp), isolation_level=None)
        try:
            con.execute("PRAGMA journal_mode = WAL")
            con.executescript(_SCHEMA)
            con.execute("BEGIN")
            con.executemany("INSERT INTO meta VALUES (?, ?)", [(k, json.dumps(v)) for k, v in meta.items()])
            con.executemany("INSERT INTO images VALUES (?, ?, ?)",
                            [(n, s, json.dumps(p)) for n, (s, p) in images.items()])
            con.executemany("INSERT INTO pairs VALUES (?, ?, ?, ?, ?, ?, ?)",
                            [(i, p["method"], p["scene"], json.dumps(p["start_pose"]), json.dumps(p["final_pose"]),
                              p["initial_image"], p["captured_image"]) for i, p in enumerate(pairs)])
            con.execute("COMMIT")
        finally:
            con.close()  # the last connection: the WAL is checkpointed into the file and removed
        if db.exists():
            raise InputError(f"{db} appeared while the study was being made; nothing was overwritten")
        try:
            os.link(tmp, db)  # fails if db exists: never replaces a file
        except FileExistsError:
            raise InputError(f"{db} appeared while the study was being made; nothing was overwritten") from None
        except OSError:  # a file system without hard links
            os.replace(tmp, db)
    finally:
        for extra in ("",) + DB_SIDECARS:
            Path(f"{tmp}{extra}").unlink(missing_ok=True)


# ------------------------------------------------------------------------------ participants and answers
class Study:
    """The request-side view of a study database: participants, their next item and their answers.
    The web server answers from several threads: each thread keeps its own connection, open until
    :meth:`close` (closing the last connection of a WAL database checkpoints it, ~10 ms: not per
    request)."""

    def __init__(self, db):
        self.db = Path(db)
        self.meta = read_meta(self.db)
        check_servable(self.db, self.meta)
        make_private(self.db)
        self._local = threading.local()
        self._all: list[sqlite3.Connection] = []
        self._lock = threading.Lock()
        self.pairs = {int(r["id"]): dict(r) for r in self._con().execute("SELECT * FROM pairs")}
        self.images = images_dir(self.db)

    def _con(self) -> sqlite3.Connection:
        con = getattr(self._local, "con", None)
        if con is None:
            con = self._local.con = connect(self.db)
            with self._lock:
                self._all.append(con)
        return con

    def close(self) -> None:
        """Close every thread's connection (call once the server has stopped)."""
        with self._lock:
            for con in self._all:
                con.close()
            self._all.clear()
        self._local = threading.local()

    # -- helpers
    def _plan(self, index: int) -> list[dict]:
        """Participant ``index``'s items in order: every pair once and the sentinels, shuffled,
        each pair's left/right placement at random (``default_rng([seed, 0x5EB, index])``); each
        item with a random id and a random link name for each side (:mod:`secrets`: the same form
        for a pair and a sentinel)."""
        rng = np.random.default_rng([int(self.meta["seed"]), 0x5EB, int(index)])
        n = len(self.pairs)
        plan = []
        for kind, j in study_items(rng, n, n, int(self.meta["n_sentinels"])):
            if kind == "pair":
                placement = "captured-left" if rng.random() < 0.5 else "captured-right"
            else:
                placement = "initial-both" if rng.random() < 0.5 else "captured-both"
            plan.append({"item": secrets.token_hex(ITEM_BYTES), "kind": kind, "pair": j, "placement": placement,
                         "left": f"{secrets.token_hex(10)}.png", "right": f"{secrets.token_hex(10)}.png"})
        return plan

    def _images(self, step: Mapping) -> tuple[str, str]:
        pair = self.pairs[step["pair"]]
        ini, cap = pair["initial_image"], pair["captured_image"]
        return {"captured-left": (cap, ini), "captured-right": (ini, cap), "initial-both": (ini, ini),
                "captured-both": (cap, cap)}[step["placement"]]

    def _participant(self, con, token: str) -> sqlite3.Row:
        if not isinstance(token, str) or not TOKEN_RE.fullmatch(token):
            raise StudyError(403, "not a session token of this study; open the study's start page for one")
        row = con.execute("SELECT * FROM participants WHERE token = ?", (token,)).fetchone()
        if row is None:
            raise StudyError(403, "unknown session token: it was not issued by this study; open the study's "
                                  "start page for one")
        return row

    # -- requests
    def new_participant(self, kind: str = "person", note: Mapping | None = None) -> str:
        """Register a participant (after consent) and return its session token (403 once the
        study has :data:`MAX_PARTICIPANTS`)."""
        token = secrets.token_urlsafe(TOKEN_BYTES)
        con = self._con()
        con.execute("BEGIN IMMEDIATE")
        try:
            index = con.execute("SELECT COUNT(*) FROM participants").fetchone()[0]
            if index >= MAX_PARTICIPANTS:
                raise StudyError(403, f"the study is full: it has its {MAX_PARTICIPANTS} participants")
            plan = self._plan(index)
            cur = con.execute("INSERT INTO participants (token, kind, note, created_at, plan) VALUES (?, ?, ?, ?, ?)",
                              (token, kind, json.dumps(note) if note is not None else None, _now(), json.dumps(plan)))
            links = []
            for step in plan:
                left, right = self._images(step)
                links += [(step["left"], cur.lastrowid, left), (step["right"], cur.lastrowid, right)]
            con.executemany("INSERT INTO links (name, participant, image) VALUES (?, ?, ?)", links)
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise
        return token

    def session(self, token) -> str | None:
        """``'active'`` (a participant who has not finished), ``'complete'``, or None (not a token of this study)."""
        try:
            row = self._participant(self._con(), token)
        except StudyError:
            return None
        return "complete" if row["completed_at"] is not None else "active"

    def known(self, token: str) -> bool:
        return self.session(token) is not None

    def image(self, name: str) -> Path | None:
        """The photograph file a link name serves, or None."""
        if not isinstance(name, str) or not IMAGE_RE.fullmatch(name):
            return None
        row = self._con().execute("SELECT image FROM links WHERE name = ?", (name,)).fetchone()
        return self.images / row["image"] if row is not None else None

    def _state(self, row, position: int, code: str | None = None) -> dict:
        plan = json.loads(row["plan"])
        out = {"position": position, "total": len(plan), "done": position >= len(plan)}
        if out["done"]:
            out["code"] = code or row["code"]
        else:
            step = plan[position]
            out["item"] = {"id": step["item"], "left": f"/img/{step['left']}", "right": f"/img/{step['right']}"}
        return out

    def next(self, token: str) -> dict:
        """The participant's next item (its id, the two photographs' URLs) and progress, or, once
        done, the completion code; records when the item was shown (for the server-side response time)."""
        con = self._con()
        row = self._participant(con, token)
        position = con.execute("SELECT COUNT(*) FROM judgements WHERE participant = ?", (row["id"],)).fetchone()[0]
        if row["shown_position"] != position:
            con.execute("UPDATE participants SET shown_position = ?, shown_at = ? WHERE id = ?",
                        (position, time.time(), row["id"]))
        return self._state(row, position)

    def answer(self, token: str, position: int, item: str, answer: str, response_ms: int | None) -> dict:
        """Record one answer, committed before returning the next item (after the last one: the
        participant's completion code, made in the same transaction). Refused, with nothing
        written: an unknown token (403), a malformed item id (422), an answer to an item that is
        not the one shown now, a second answer to one (409), an answer not in left / right / tie (422)."""
        if answer not in ANSWERS:
            raise StudyError(422, f"answer must be one of {', '.join(ANSWERS)}, got {answer!r}")
        if not isinstance(item, str) or not ITEM_RE.fullmatch(item):
            raise StudyError(422, f"unknown item {item!r}: an item id is the one the study's next item carries")
        con = self._con()
        con.execute("BEGIN IMMEDIATE")
        code = None
        try:
            row = self._participant(con, token)
            plan = json.loads(row["plan"])
            expected = con.execute("SELECT COUNT(*) FROM judgements WHERE participant = ?",
                                   (row["id"],)).fetchone()[0]
            if position < expected:
                raise StudyError(409, f"position {position} was already answered (a repeated or replayed "
                                      f"submission); the next is {expected}")
            if expected >= len(plan):
                raise StudyError(409, "this participant has answered every pair: the study is complete")
            if position != expected:
                raise StudyError(409, f"position {position} has not been shown yet; the next is {expected}")
            step = plan[position]
            if step["item"] != item:
                raise StudyError(409, f"item {item!r} is not the one shown at position {position}")
            captured_left = step["placement"] == "captured-left"
            score = judgement_score(answer, captured_left) if step["kind"] == "pair" else None
            t = time.time()
            server_ms = (int(round(1000 * (t - row["shown_at"])))
                         if row["shown_position"] == position and row["shown_at"] is not None else None)
            con.execute("INSERT INTO judgements (participant, position, item, kind, pair, method, placement, "
                        "answer, score, answered_at, response_ms, server_ms) VALUES (?,?,?,?,?,?,?,?,?,?,?,?)",
                        (row["id"], position, item, step["kind"], step["pair"],
                         self.pairs[step["pair"]]["method"], step["placement"], answer, score, _now(),
                         response_ms, server_ms))
            con.execute("UPDATE participants SET shown_position = ?, shown_at = ? WHERE id = ?",
                        (position + 1, t, row["id"]))
            if position + 1 == len(plan):  # the last answer: the participant's session ends with a code
                code = new_code()
                while con.execute("SELECT 1 FROM participants WHERE code = ?", (code,)).fetchone():
                    code = new_code()
                con.execute("UPDATE participants SET completed_at = ?, code = ? WHERE id = ?",
                            (_now(), code, row["id"]))
            con.execute("COMMIT")
        except BaseException:
            if con.in_transaction:
                con.execute("ROLLBACK")
            raise
        return self._state(row, position + 1, code)


def read_rows(db) -> tuple[dict, list[dict], list[dict]]:
    """``(meta, participants, judgements)`` of a study database, read-only; participants with
    their plan length, note, ``completed_at`` and completion ``code`` (None until they finish),
    judgements in order. (A schema-1 database has no codes stored: its page showed the session
    token's first 8 characters, given here as ``code``.)"""
    meta = read_meta(db)
    v2 = int(meta["schema"]) >= 2
    con = connect(db, readonly=True)
    try:
        parts = []
        cols = "id, token, kind, note, created_at, plan" + (", completed_at, code" if v2 else "")
        for r in con.execute(f"SELECT {cols} FROM participants ORDER BY id"):
            parts.append({"participant": int(r["id"]), "kind": r["kind"], "created_at": r["created_at"],
                          "note": json.loads(r["note"]) if r["note"] else None,
                          "n_items": len(json.loads(r["plan"])),
                          "completed_at": r["completed_at"] if v2 else None,
                          "code": r["code"] if v2 else r["token"][:8]})
        js = [dict(r) for r in con.execute(
            "SELECT j.*, p.scene FROM judgements j JOIN pairs p ON p.id = j.pair ORDER BY j.participant, j.position")]
    finally:
        con.close()
    return meta, parts, js


__all__ = ["Study", "StudyError", "prepare_study", "read_meta", "read_rows", "images_dir", "image_name",
           "study_pairs", "connect", "normalize_code", "make_private", "check_servable", "MAX_PHOTOS",
           "MIN_PHOTO_SIZE", "MAX_PHOTO_SIZE", "SCHEMA_VERSION", "READABLE_SCHEMAS"]
