"""Simulated participants taking the web study through its HTTP endpoints.

``autophoto study simulate --db study.sqlite --participants N`` starts the study's server in this
process on a free port of 127.0.0.1 and sends N panel participants through the same endpoints a
browser uses (consent, next item, answer), so a simulated and a real study share one path, one
database and one analysis (``autophoto study analyze``).

The participants are those of the simulated study (:func:`autophoto.evaluation.study.preference_study`,
``autophoto study``): participant ``i`` is rater ``i`` of its shuffled :class:`~autophoto.aesthetics.rater.Panel`,
careless with the same probability (the same participants are careless for the same seed), and
answers through :class:`~autophoto.evaluation.study.SimulatedParticipant`. What differs is who
decides the order and the left/right placement: here the server, as for a person. A participant
sees two photograph URLs; it judges the views they show re-rendered at the simulated study's size
(:data:`SIM_VIEW_SIZE`) with depth and segmentation, which the panel's raters read (the database
records what each photograph shows and which photograph each URL serves: :class:`ShownPhotos`,
in place of looking at it). A sentinel is recognised as a person does: the same photograph twice. Participants already in the database (of earlier runs) are continued: a second run of 10
adds participants 10-19.
"""

from __future__ import annotations

import http.client
import json
import threading
import urllib.parse
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ...errors import InputError, OperationError
from ..study import DEFAULT_CARELESS_RATE, SimulatedParticipant, simulated_panelists
from .store import MAX_PARTICIPANTS, check_renderable, connect, read_meta

#: The simulated study renders the views its raters judge at this size (preference_study's ``size``).
SIM_VIEW_SIZE = 128


class Client:
    """A small JSON client of one study server over one kept-alive HTTP connection (reopened when
    the server closed it): ``client.call(method, path, body) -> (status, JSON reply)``, 4xx and 5xx
    replies returned, not raised."""

    def __init__(self, base_url: str, timeout: float = 30.0):
        parts = urllib.parse.urlsplit(base_url)
        if parts.scheme != "http" or not parts.hostname:
            raise InputError(f"not an http:// URL of a study server: {base_url!r}")
        self.host, self.port, self.timeout = parts.hostname, parts.port or 80, float(timeout)
        self.conn: http.client.HTTPConnection | None = None

    def call(self, method: str, path: str, body: Mapping | None = None) -> tuple[int, dict]:
        data = json.dumps(body).encode() if body is not None else None
        headers = {"Content-Type": "application/json"} if data is not None else {}
        for attempt in (0, 1):
            if self.conn is None:
                self.conn = http.client.HTTPConnection(self.host, self.port, timeout=self.timeout)
            try:
                self.conn.request(method, path, body=data, headers=headers)
                r = self.conn.getresponse()
                raw = r.read()
                break
            except (ConnectionError, http.client.RemoteDisconnected, http.client.BadStatusLine):
                self.close()
                if attempt:
                    raise
        if r.getheader("connection", "").lower() == "close":
            self.close()
        try:
            return r.status, json.loads(raw or b"{}")
        except ValueError:
            return r.status, {"error": raw.decode("utf-8", "replace")}

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
            self.conn = None


def http_json(method: str, url: str, body: Mapping | None = None, timeout: float = 30.0) -> tuple[int, dict]:
    """``(status, JSON reply)`` of one request to ``url`` on its own connection."""
    parts = urllib.parse.urlsplit(url)
    c = Client(f"{parts.scheme}://{parts.netloc}", timeout)
    try:
        return c.call(method, parts.path + (f"?{parts.query}" if parts.query else ""), body)
    finally:
        c.close()


def panel_views(db, panel, size: int = SIM_VIEW_SIZE) -> dict:
    """``{photograph name: what the panel compares}`` for every photograph of the study: its
    scene and pose re-rendered at ``size`` with depth and segmentation (analysed once for the
    real Panel)."""
    from ...aesthetics.rater import Panel, analyse
    from ...world.render import Renderer
    from ...world.scenes import make_scene

    check_renderable(db, read_meta(db))
    con = connect(db, readonly=True)
    try:
        rows = [(r["name"], r["scene"], json.loads(r["pose"])) for r in con.execute("SELECT * FROM images")]
    finally:
        con.close()
    real = isinstance(panel, Panel)
    by_scene: dict = {}
    for name, scene, pose in rows:
        by_scene.setdefault(scene, []).append((name, pose))
    out = {}
    for scene, items in by_scene.items():
        fam, _, s = scene.partition("/")
        with Renderer(make_scene(fam, int(s)), int(size), int(size)) as r:
            for name, pose in items:
                v = r.render(tuple(pose))
                out[name] = analyse(v) if real else v
    return out


class ShownPhotos:
    """``shown(url) -> photograph name``: what a photograph URL of the study in ``db`` shows (its
    link in the database), as a participant looking at it sees it; usable from several threads."""

    def __init__(self, db):
        self.con = connect(db, readonly=True)
        self.lock = threading.Lock()

    def __call__(self, url: str) -> str:
        name = str(url).rsplit("/", 1)[-1]
        with self.lock:
            row = self.con.execute("SELECT image FROM links WHERE name = ?", (name,)).fetchone()
        if row is None:
            raise OperationError(f"the study server showed a photograph URL the database does not know: {url!r}")
        return row[0]

    def close(self) -> None:
        self.con.close()


def take_study(base_url: str, who: SimulatedParticipant, views: Mapping, note: Mapping | None = None,
               timeout: float = 30.0, shown: Callable[[str], str] | None = None) -> dict:
    """One participant through the endpoints: consent, then each item until done; ``shown(url)``
    says which photograph (a key of ``views``) a URL shows (:class:`ShownPhotos`). Returns
    ``{"token", "answers": [(position, item, answer), ...], "code"}`` (every answer the server
    accepted, the completion code)."""
    if shown is None:
        raise InputError("take_study needs shown(url) -> photograph name (ShownPhotos(db))")
    client = Client(base_url, timeout)
    try:
        status, reply = client.call("POST", "/api/start", {"consent": True, "simulated": dict(note or {})})
        if status != 201:
            raise OperationError(f"the study server refused a new participant ({status}): {reply.get('error', reply)}")
        token = reply["token"]
        status, state = client.call("GET", f"/api/s/{token}/next")
        answers = []
        while status == 200 and not state["done"]:
            item = state["item"]
            left, right = (shown(item[k]) for k in ("left", "right"))
            ans = who.answer_sentinel(views[left]) if left == right else who.answer(views[left], views[right])
            body = {"position": state["position"], "item": item["id"], "answer": ans, "response_ms": 0}
            status, state = client.call("POST", f"/api/s/{token}/answer", body)
            if status == 200:
                answers.append((body["position"], body["item"], ans))
    finally:
        client.close()
    if status != 200:
        raise OperationError(f"the study server answered {status}: {state.get('error', state)}")
    return {"token": token, "answers": answers, "code": state.get("code")}


def simulate(db, n_participants: int, *, seed: int | None = None, careless_rate: float = DEFAULT_CARELESS_RATE,
             panel=None, concurrency: int = 1, base_url: str | None = None, views: Mapping | None = None,
             progress: Callable[[str], None] | None = print) -> list[dict]:
    """Send ``n_participants`` simulated panel participants through the study in ``db``: through a
    server started in this process on a free port of 127.0.0.1 (or the one at ``base_url``),
    ``concurrency`` at a time. ``seed`` (default: the study's) picks the raters and the careless
    ones as ``autophoto study --seed`` does. Returns each participant's ``{"index", "rater",
    "careless", "token", "answers"}``."""
    from ...aesthetics.rater import Panel

    if isinstance(n_participants, bool) or not isinstance(n_participants, int) or not \
            1 <= n_participants <= MAX_PARTICIPANTS:
        raise InputError(f"n_participants must be an integer in [1, {MAX_PARTICIPANTS}], got {n_participants!r}")
    if not 0.0 <= float(careless_rate) <= 1.0:
        raise InputError(f"careless_rate must be in [0, 1], got {careless_rate!r}")
    if not 1 <= int(concurrency) <= 64:
        raise InputError(f"concurrency must be in [1, 64], got {concurrency!r}")
    db = Path(db)
    meta = read_meta(db)
    seed = int(meta["seed"] if seed is None else seed)
    panel = panel if panel is not None else Panel()
    con = connect(db, readonly=True)
    try:
        done = con.execute("SELECT COUNT(*) FROM participants WHERE kind = 'simulated'").fetchone()[0]
    finally:
        con.close()
    if views is None:
        if progress:
            progress(f"rendering the study's {meta['n_pairs']} pairs at {SIM_VIEW_SIZE} px for the panel's raters")
        views = panel_views(db, panel)
    people = simulated_panelists(panel, int(n_participants), seed, careless_rate, start=done)
    panel_id = getattr(panel, "hash", type(panel).__name__)

    def one(url: str, person) -> dict:
        i, rater, careless, prng = person
        who = SimulatedParticipant(panel, rater, careless, prng)
        note = {"index": i, "rater": rater, "careless": careless, "seed": seed, "panel": panel_id}
        return {"index": i, "rater": rater, "careless": careless, **take_study(url, who, views, note, shown=shown)}

    def run(url: str) -> list[dict]:
        if progress:
            progress(f"{n_participants} simulated participants ({done} before them) through {url}")
        with ThreadPoolExecutor(max_workers=int(concurrency)) as pool:
            return list(pool.map(lambda p: one(url, p), people))

    shown = ShownPhotos(db)
    try:
        if base_url is not None:
            return run(base_url)
        from .app import make_app
        from .server import InProcessServer

        with InProcessServer(make_app(db, allow_simulated=True)) as server:
            return run(server.url)
    finally:
        shown.close()



def simulated_web_study(results: Mapping, n_participants: int, *, folder=None, photos: int | None = None,
                        photo_size: int | None = None, seed: int | None = None,
                        careless_rate: float = DEFAULT_CARELESS_RATE) -> dict:
    """The web study end to end, with simulated participants and nothing printed: ``results`` (an
    ``autophoto evaluate --json`` dict) saved as ``folder/T2.json``, a study database made from it
    (:func:`~autophoto.evaluation.studyweb.store.prepare_study`: ``photos`` pairs, their
    photographs rendered at ``photo_size``), ``n_participants`` simulated participants sent through
    a server started in this process (:func:`simulate`), and the database analysed
    (:func:`~autophoto.evaluation.studyweb.analysis.analyze`, whose result this returns, with
    ``folder``). ``folder``: a new temporary folder by default; one that already holds the study
    adds participants to it (the same results only)."""
    import tempfile

    from ..protocol import dumps_results, save_results
    from .analysis import analyze
    from .store import prepare_study

    folder = Path(folder) if folder is not None else Path(tempfile.mkdtemp(prefix="autophoto-study-"))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "T2.json"
    if not path.is_file():
        save_results(results, path)
    elif path.read_text() != dumps_results(results):
        raise InputError(f"{path} holds other results than these: give another folder for this study")
    db = folder / "study.sqlite"
    prepare_study(db, results, path, photos=photos, photo_size=photo_size, seed=seed, progress=None)
    simulate(db, int(n_participants), seed=seed, careless_rate=careless_rate, progress=None)
    return {**analyze(db), "folder": str(folder)}

__all__ = ["simulate", "simulated_web_study", "take_study", "ShownPhotos", "panel_views", "http_json", "SIM_VIEW_SIZE", "MAX_PARTICIPANTS"]
