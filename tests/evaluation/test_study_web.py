"""The preference study with people (evaluation/studyweb, `autophoto study serve | simulate | analyze`):
the database, the HTTP endpoints and what they refuse, concurrency, a server SIGKILLed mid-study,
the analysis (the simulated study's statistics) and the command line. The real-browser sessions
are in test_study_web_browser.py."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from autophoto.cli import main
from autophoto.evaluation.study import pairs_from_records, preference_stats
from autophoto.evaluation.studyweb.analysis import analyze, judgements_csv
from autophoto.evaluation.studyweb.app import make_app
from autophoto.evaluation.studyweb.server import InProcessServer, spawn_server
from autophoto.evaluation.studyweb.simulation import Client, simulate
from autophoto.evaluation.studyweb.store import Study, images_dir, prepare_study, read_meta, study_pairs

ROOT = Path(__file__).resolve().parents[2]
# (scene, start pose, final pose): navigable seeded starts of two scenes, the final the better
# view of two by the panel's mean rater most of the time (a preference above 0.5)
PAIRS = [("apartments/1000", [4.6, 5.55, 260], [3.05, 1.7, 300]), ("apartments/1000", [0.45, 5.1, 110], [1.4, 3.8, 80]),
         ("apartments/1000", [4.2, 3.8, 160], [1.05, 0.3, 110]), ("apartments/1000", [2.65, 3.45, 300], [2.25, 0.85, 190]),
         ("apartments/1000", [8.95, 4.95, 180], [1.45, 1.75, 330]), ("apartments/1000", [0.3, 4.4, 40], [2.15, 1.05, 100]),
         ("lofts/2000", [4.95, 6.7, 330], [6.95, 1.8, 240]), ("lofts/2000", [7.0, 4.95, 290], [4.0, 5.25, 170]),
         ("lofts/2000", [8.85, 1.75, 0], [2.05, 0.85, 230]), ("lofts/2000", [2.65, 5.55, 20], [6.55, 6.5, 320])]
PHOTOS, SIZE = 4, 16  # 4 pairs (+ 3 sentinels) of 16 px photographs: a study in ~1 s


def fake_results(world=None) -> dict:
    """An `autophoto evaluate --json`-shaped dict: autophoto's episodes and imitation's (start and
    final swapped, a method worse than its starts)."""
    def record(i, scene, start, final):
        family, seed = scene.split("/")
        return {"scene": scene, "family": family, "scene_seed": int(seed), "episode": i, "start_pose": start,
                "final_pose": final, "start_score": 0.0, "final_score": 1.0, "tau": 0.5, "success": True,
                "better_than_init": True, "steps": 5, "probes": 0, "collisions": 0, "forced_capture": False}

    eps = [record(i, s, a, b) for i, (s, a, b) in enumerate(PAIRS)]
    swapped = [record(i, s, b, a) for i, (s, a, b) in enumerate(PAIRS)]
    kw = {} if world is None else {"world": world}
    return {"config": {"scenes": [["apartments", 1000], ["lofts", 2000]], "env_kwargs": kw},
            "episodes": {"autophoto": eps, "imitation": swapped}}


def write_results(path: Path, world=None) -> Path:
    path.write_text(json.dumps(fake_results(world)))
    return path


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    """A study database (4 pairs of autophoto's, 16 px photographs) made once; copy it with ``study_copy``."""
    d = tmp_path_factory.mktemp("study-template")
    res = write_results(d / "T2.json")
    prepare_study(d / "study.sqlite", fake_results(), res, photos=PHOTOS, photo_size=SIZE, progress=None)
    return d


@pytest.fixture
def study_copy(template, tmp_path):
    """A fresh copy of the template study (database, photographs, results file) in tmp_path."""
    for name in ("study.sqlite", "T2.json"):
        shutil.copy2(template / name, tmp_path / name)
    shutil.copytree(images_dir(template / "study.sqlite"), images_dir(tmp_path / "study.sqlite"))
    return tmp_path / "study.sqlite"


@pytest.fixture(scope="module")
def views(template):
    """The panel's views of the template study's photographs (rendered once)."""
    from autophoto.aesthetics.rater import Panel
    from autophoto.evaluation.studyweb.simulation import panel_views

    panel = Panel()
    return panel, panel_views(template / "study.sqlite", panel)


def dump(db) -> dict:
    """Every row of the participants and judgements tables (what a refused request must not change)."""
    con = sqlite3.connect(str(db))
    try:
        return {t: con.execute(f"SELECT * FROM {t} ORDER BY id").fetchall() for t in ("participants", "judgements")}
    finally:
        con.close()


# ------------------------------------------------------------------------------ the database
def test_the_study_uses_the_simulated_studys_pairs_and_renders_each_photograph_once(template):
    db = template / "study.sqlite"
    meta = read_meta(db)
    assert meta["n_pairs"] == PHOTOS and meta["photos"] == PHOTOS and "world" not in meta
    assert meta["methods"] == ["autophoto"] and meta["n_sentinels"] == 3
    want = pairs_from_records(fake_results()["episodes"]["autophoto"], n=PHOTOS, seed=0)
    got = Study(db).pairs
    assert [(p["scene"], json.loads(p["start_pose"]), json.loads(p["final_pose"])) for p in got.values()] == [
        (f"{k[0]}/{k[1]}", [a.x, a.y, a.yaw_deg], [b.x, b.y, b.yaw_deg]) for k, a, b in want]
    pngs = sorted(images_dir(db).glob("*.png"))
    assert len(pngs) == 2 * PHOTOS and all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    con = sqlite3.connect(str(db))
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    con.close()
    # opening it again renders nothing (and a missing photograph is rendered again)
    mtimes = {p.name: p.stat().st_mtime_ns for p in pngs}
    prepare_study(db, progress=None)
    assert {p.name: p.stat().st_mtime_ns for p in images_dir(db).glob("*.png")} == mtimes


def test_an_existing_database_from_other_inputs_is_refused_never_overwritten(study_copy, tmp_path):
    before = study_copy.read_bytes()
    other = tmp_path / "other.json"
    res = fake_results()
    res["episodes"]["autophoto"] = res["episodes"]["autophoto"][::-1]
    other.write_text(json.dumps(res))
    with pytest.raises(ValueError, match=r"results_sha256: .* stored.*never overwritten.*choose another --db"):
        prepare_study(study_copy, res, other, progress=None)
    with pytest.raises(ValueError, match=r"photos: 4 stored, 8 now"):
        prepare_study(study_copy, fake_results(), tmp_path / "T2.json", photos=8, progress=None)
    assert study_copy.read_bytes() == before
    # the same inputs (or none) open it
    assert prepare_study(study_copy, fake_results(), tmp_path / "T2.json", photos=PHOTOS, progress=None)["n_pairs"] == 4


def test_study_pairs_of_several_methods_and_a_study_of_the_retired_looks_is_not_served(tmp_path):
    from autophoto.paths import RETIRED_AT

    pairs = study_pairs(fake_results(), ["autophoto", "imitation"], 3, 0)
    assert [p["method"] for p in pairs] == ["autophoto"] * 3 + ["imitation"] * 3
    db = tmp_path / "s.sqlite"
    prepare_study(db, fake_results(), write_results(tmp_path / "t2.json"), photos=1, photo_size=SIZE, progress=None)
    # a study of an earlier version records the looks its photographs were rendered in
    con = sqlite3.connect(str(db))
    con.execute("INSERT INTO meta VALUES ('world', '2')")
    con.commit()
    assert prepare_study(db, progress=None)["world"] == 2  # the looks kept: served
    con.execute("UPDATE meta SET value = '1' WHERE key = 'world'")
    con.commit()
    con.close()
    with pytest.raises(ValueError, match=f"made with world=1.*git checkout {RETIRED_AT}"):
        prepare_study(db, progress=None)
    assert read_meta(db)["world"] == 1  # its judgements are still read (study analyze)


# ------------------------------------------------------------------------------ the endpoints
def _start(c: Client) -> str:
    status, r = c.call("POST", "/api/start", {"consent": True})
    assert status == 201, r
    return r["token"]


def _plan(db, token: str) -> list[dict]:
    con = sqlite3.connect(str(db))
    try:
        return json.loads(con.execute("SELECT plan FROM participants WHERE token = ?", (token,)).fetchone()[0])
    finally:
        con.close()


def test_a_participant_sees_every_pair_and_three_sentinels_in_its_own_order(study_copy):
    from autophoto.evaluation.studyweb.simulation import ShownPhotos

    shown = ShownPhotos(study_copy)
    with InProcessServer(make_app(study_copy)) as s:
        c = Client(s.url)
        plans = []
        for _ in range(3):
            tok = _start(c)
            status, st = c.call("GET", f"/api/s/{tok}/next")
            seen = []
            while not st["done"]:
                assert st["total"] == PHOTOS + 3
                seen.append((st["item"]["id"], shown(st["item"]["left"]), shown(st["item"]["right"])))
                status, st = c.call("POST", f"/api/s/{tok}/answer",
                                    {"position": st["position"], "item": st["item"]["id"], "answer": "left"})
                assert status == 200, st
            plans.append((seen, _plan(study_copy, tok)))
        c.close()
    shown.close()
    for seen, plan in plans:
        assert [i for i, _, _ in seen] == [step["item"] for step in plan]
        assert sorted(step["pair"] for step in plan if step["kind"] == "pair") == list(range(PHOTOS))
        assert sum(step["kind"] == "sentinel" for step in plan) == 3
        # a sentinel shows one photograph twice, a pair two
        assert all((left == right) == (step["kind"] == "sentinel") for (_, left, right), step in zip(seen, plan))
    assert len({tuple(step["pair"] for step in plan) for _, plan in plans}) > 1  # a random order per participant
    rows = dump(study_copy)["judgements"]
    assert len(rows) == 3 * (PHOTOS + 3)
    # placement: each pair's captured photo on either side, across participants
    con = sqlite3.connect(str(study_copy))
    assert {r[0] for r in con.execute("SELECT placement FROM judgements WHERE kind = 'pair'")} == {
        "captured-left", "captured-right"}
    con.close()


BAD = [  # (what, request builder -> (method, path, body), status)
    ("a replayed answer", lambda tok, st: ("POST", f"/api/s/{tok}/answer",
                                           {"position": 0, "item": st["first"], "answer": "right"}), 409),
    ("a duplicate of the answer just given, sent twice", lambda tok, st: (
        "POST", f"/api/s/{tok}/answer", {"position": 0, "item": st["first"], "answer": "left"}), 409),
    ("an answer ahead of the item shown", lambda tok, st: ("POST", f"/api/s/{tok}/answer",
                                                           {"position": 5, "item": st["next"], "answer": "left"}), 409),
    ("a known item at the wrong position", lambda tok, st: ("POST", f"/api/s/{tok}/answer",
                                                            {"position": 1, "item": st["other"], "answer": "left"}), 409),
    ("an unknown pair id", lambda tok, st: ("POST", f"/api/s/{tok}/answer",
                                            {"position": 1, "item": "p999", "answer": "left"}), 422),
    ("a malformed item id", lambda tok, st: ("POST", f"/api/s/{tok}/answer",
                                             {"position": 1, "item": "'; DROP TABLE judgements", "answer": "left"}), 422),
    ("an unknown answer", lambda tok, st: ("POST", f"/api/s/{tok}/answer",
                                           {"position": 1, "item": st["next"], "answer": "up"}), 422),
    ("an unknown field", lambda tok, st: ("POST", f"/api/s/{tok}/answer",
                                          {"position": 1, "item": st["next"], "answer": "left", "score": 1}), 422),
    ("a negative response time", lambda tok, st: ("POST", f"/api/s/{tok}/answer", {
        "position": 1, "item": st["next"], "answer": "left", "response_ms": -5}), 422),
    ("a foreign session token", lambda tok, st: ("POST", "/api/s/Zm9yZWlnbi10b2tlbi0xMjM0/answer",
                                                 {"position": 1, "item": st["next"], "answer": "left"}), 403),
    ("a malformed session token", lambda tok, st: ("POST", "/api/s/x/answer",
                                                   {"position": 1, "item": st["next"], "answer": "left"}), 403),
    ("a foreign token asking for its next pair", lambda tok, st: ("GET", "/api/s/Zm9yZWlnbi10b2tlbi0xMjM0/next",
                                                                  None), 403),
    ("a participant claiming to be simulated", lambda tok, st: ("POST", "/api/start",
                                                                {"consent": True, "simulated": {"rater": 1}}), 403),
    ("a start without consent", lambda tok, st: ("POST", "/api/start", {"consent": False}), 422),
    ("an oversized body", lambda tok, st: ("POST", f"/api/s/{tok}/answer", {
        "position": 1, "item": st["next"], "answer": "left", "pad": "x" * 10_000}), 413),
]


def test_bad_requests_get_4xx_and_write_nothing(study_copy):
    with InProcessServer(make_app(study_copy)) as s:
        c = Client(s.url)
        tok = _start(c)
        _, st = c.call("GET", f"/api/s/{tok}/next")
        first = st["item"]["id"]
        status, st = c.call("POST", f"/api/s/{tok}/answer", {"position": 0, "item": first, "answer": "left"})
        assert status == 200
        other = next(step["item"] for step in _plan(study_copy, tok) if step["item"] not in (first, st["item"]["id"]))
        ctx = {"first": first, "next": st["item"]["id"], "other": other}
        before = dump(study_copy)
        for what, build, want in BAD:
            method, path, body = build(tok, ctx)
            status, reply = c.call(method, path, body)
            assert status == want, f"{what}: {status} {reply}"
            assert reply.get("error"), f"{what}: no error message"
            assert dump(study_copy) == before, f"{what} wrote to the database"
        # a chunked body over the limit (no Content-Length to refuse it by)
        import http.client

        h = http.client.HTTPConnection("127.0.0.1", int(s.url.rsplit(":", 1)[1].strip("/")))
        h.putrequest("POST", f"/api/s/{tok}/answer")
        h.putheader("Transfer-Encoding", "chunked")
        h.putheader("Content-Type", "application/json")
        h.endheaders()
        try:
            for _ in range(6):
                h.send(b"400\r\n" + b"y" * 1024 + b"\r\n")
            h.send(b"0\r\n\r\n")
            status = h.getresponse().status
        except (ConnectionResetError, BrokenPipeError):
            # the server answered 413 and closed while the rest of the body was still being sent:
            # on a fast machine the reset reaches us before the reply can be read
            status = 413
        assert status == 413
        h.close()
        assert dump(study_copy) == before
        # the participant goes on where it was
        status, st2 = c.call("GET", f"/api/s/{tok}/next")
        assert status == 200 and st2["position"] == 1 and st2["item"]["id"] == ctx["next"]
        # pages and photographs: an unknown session page is 403, a photograph outside the folder 404
        assert c.call("GET", "/s/Zm9yZWlnbi10b2tlbi0xMjM0")[0] == 403
        assert c.call("GET", "/img/..%2Fstudy.sqlite")[0] == 404
        assert c.call("GET", st2["item"]["left"])[0] == 200  # a PNG (the reply is not JSON: status only)
        c.close()


def test_a_full_study_takes_no_more_participants(study_copy, monkeypatch):
    from autophoto.evaluation.studyweb import store

    monkeypatch.setattr(store, "MAX_PARTICIPANTS", 1)
    with InProcessServer(make_app(study_copy)) as s:
        c = Client(s.url)
        _start(c)
        before = dump(study_copy)
        status, reply = c.call("POST", "/api/start", {"consent": True})
        c.close()
    assert status == 403 and "the study is full" in reply["error"] and dump(study_copy) == before


def test_the_server_listens_on_loopback_only(study_copy):
    with InProcessServer(make_app(study_copy)) as s:
        host, port = s.sock.getsockname()[:2]
        assert host == "127.0.0.1"
        addrs = {a[4][0] for a in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)} - {"127.0.0.1"}
        for a in addrs:  # another address of this machine: refused
            with pytest.raises(OSError):
                socket.create_connection((a, port), timeout=2).close()


# ------------------------------------------------------------------------------ sessions, privacy, the network
def _raw(url: str, method: str, path: str, body=None, headers=None):
    """``(status, response headers, raw body)`` of one request with exactly these headers (a
    ``Host`` among them replaces the one http.client would send)."""
    import http.client

    h = http.client.HTTPConnection("127.0.0.1", _port(url), timeout=30)
    try:
        data = json.dumps(body).encode() if body is not None else None
        h.request(method, path, body=data, headers={**({"Content-Type": "application/json"} if data else {}),
                                                     **(headers or {})})
        r = h.getresponse()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
    finally:
        h.close()


def _set_cookie(headers) -> tuple[str, int | None]:
    """The study cookie a response sets: ``(value, max-age)``."""
    from http.cookies import SimpleCookie

    jar = SimpleCookie(headers.get("set-cookie", ""))
    assert "autophoto_study" in jar, headers
    age = jar["autophoto_study"]["max-age"]
    return jar["autophoto_study"].value, int(age) if age else None


def test_a_finished_participant_ends_their_session_and_the_next_visitor_starts_anew(study_copy):
    with InProcessServer(make_app(study_copy)) as s:
        status, headers, raw = _raw(s.url, "POST", "/api/start", {"consent": True})
        tok = json.loads(raw)["token"]
        value, age = _set_cookie(headers)
        assert status == 201 and value == tok and 0 < age <= 24 * 3600  # kept for hours, not months
        cookie = {"Cookie": f"autophoto_study={tok}"}
        status, headers, _ = _raw(s.url, "GET", "/", headers=cookie)
        assert status == 303 and headers["location"] == f"/s/{tok}"  # unfinished: back to their page
        plan = _plan(study_copy, tok)
        for k, step in enumerate(plan):
            status, headers, raw = _raw(s.url, "POST", f"/api/s/{tok}/answer",
                                        {"position": k, "item": step["item"], "answer": "tie"}, cookie)
            assert status == 200
        assert json.loads(raw)["done"] and _set_cookie(headers) == ("", 0)  # the last answer ends the session
        # the next person at this browser (the cookie still sent): the consent page, the cookie removed
        status, headers, raw = _raw(s.url, "GET", "/", headers=cookie)
        assert status == 200 and b'id="consent-page"' in raw and _set_cookie(headers) == ("", 0)
        status, _, raw = _raw(s.url, "POST", "/api/start", {"consent": True}, cookie)
        assert status == 201 and json.loads(raw)["token"] != tok
    con = sqlite3.connect(str(study_copy))
    assert con.execute("SELECT COUNT(*) FROM participants").fetchone()[0] == 2
    con.close()


def test_the_new_participant_link_ends_the_browser_session(study_copy):
    with InProcessServer(make_app(study_copy)) as s:
        status, _, raw = _raw(s.url, "POST", "/api/start", {"consent": True})
        tok = json.loads(raw)["token"]
        cookie = {"Cookie": f"autophoto_study={tok}"}
        step = _plan(study_copy, tok)[0]
        assert _raw(s.url, "POST", f"/api/s/{tok}/answer", {"position": 0, "item": step["item"], "answer": "left"},
                    cookie)[0] == 200
        status, headers, _ = _raw(s.url, "GET", "/new", headers=cookie)  # the one before left half-way
        assert status == 303 and headers["location"] == "/" and _set_cookie(headers) == ("", 0)
        status, _, raw = _raw(s.url, "GET", "/")
        assert status == 200 and b'id="consent-page"' in raw
        # the one before can still go on from their own page's address
        status, _, raw = _raw(s.url, "GET", f"/api/s/{tok}/next")
        assert status == 200 and json.loads(raw)["position"] == 1


def test_nothing_the_api_shows_tells_a_sentinel_from_a_pair(study_copy):
    with InProcessServer(make_app(study_copy)) as s:
        c = Client(s.url)
        tok = _start(c)
        plan = _plan(study_copy, tok)
        states, images = [], {}
        _, st = c.call("GET", f"/api/s/{tok}/next")
        while not st["done"]:
            states.append(st)
            for side in ("left", "right"):
                status, headers, raw = _raw(s.url, "GET", st["item"][side])
                assert status == 200 and raw[:4] == b"\x89PNG"
                images[st["item"][side]] = {k: v for k, v in headers.items() if k not in ("content-length", "date")}
            _, st = c.call("POST", f"/api/s/{tok}/answer", {"position": st["position"], "item": st["item"]["id"],
                                                            "answer": "tie"})
        c.close()
    kinds = [step["kind"] for step in plan]
    assert kinds.count("sentinel") == 3 and kinds.count("pair") == PHOTOS  # the server knows which is which
    ids = [x["item"]["id"] for x in states]
    urls = [x["item"][side] for x in states for side in ("left", "right")]
    assert len(set(ids)) == len(ids) and all(re.fullmatch(r"[0-9a-f]{16}", i) for i in ids)  # one form of id
    assert len(set(urls)) == len(urls) and all(re.fullmatch(r"/img/[0-9a-f]{20}\.png", u) for u in urls)
    assert {json.dumps(sorted(x["item"])) for x in states} == {json.dumps(["id", "left", "right"])}
    assert len({json.dumps(h, sort_keys=True) for h in images.values()}) == 1  # no ETag / Last-Modified to compare
    from autophoto.evaluation.studyweb.simulation import ShownPhotos

    shown = ShownPhotos(study_copy)
    try:  # yet a sentinel's two URLs show one photograph, a pair's two
        assert [shown(x["item"]["left"]) == shown(x["item"]["right"]) for x in states] == [k == "sentinel" for k in kinds]
    finally:
        shown.close()


def test_a_foreign_host_or_origin_is_refused_and_writes_nothing(study_copy):
    with InProcessServer(make_app(study_copy)) as s:
        port = _port(s.url)
        for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}"):
            assert _raw(s.url, "GET", "/", headers={"Host": host})[0] == 200, host
        before = dump(study_copy)
        for host in (f"attacker.example:{port}", "attacker.example", f"127.0.0.1:{port + 1}", ""):
            for method, path, body in (("GET", "/", None), ("GET", "/api/info", None),
                                       ("POST", "/api/start", {"consent": True})):
                status, _, raw = _raw(s.url, method, path, body, {"Host": host})
                assert status in (421, 403) and json.loads(raw)["error"], (host, path, status)
        for origin in ("http://attacker.example", f"http://attacker.example:{port}", "null",
                       f"https://127.0.0.1:{port}", f"http://127.0.0.1:{port + 1}"):
            status, _, raw = _raw(s.url, "POST", "/api/start", {"consent": True}, {"Origin": origin})
            assert status == 403 and "another site" in json.loads(raw)["error"], origin
        assert _raw(s.url, "POST", "/api/start", {"consent": True}, {"Sec-Fetch-Site": "cross-site"})[0] == 403
        assert dump(study_copy) == before
        # the study's own pages (and clients that send no Origin) are served
        assert _raw(s.url, "POST", "/api/start", {"consent": True}, {"Origin": f"http://127.0.0.1:{port}"})[0] == 201
        assert _raw(s.url, "POST", "/api/start", {"consent": True})[0] == 201


def test_the_database_and_its_wal_are_readable_by_their_owner_only(tmp_path):
    old = os.umask(0o022)
    try:
        db = tmp_path / "private.sqlite"
        prepare_study(db, fake_results(), write_results(tmp_path / "T2.json"), photos=1, photo_size=SIZE,
                      progress=None)
        assert db.stat().st_mode & 0o777 == 0o600
        study = Study(db)
        try:
            study.new_participant()  # a write: the WAL and its index exist while the study is open
            sidecars = [Path(f"{db}{x}") for x in ("-wal", "-shm", "-journal") if Path(f"{db}{x}").exists()]
            assert sidecars and all(p.stat().st_mode & 0o777 == 0o600 for p in sidecars), sidecars
        finally:
            study.close()
        # a database readable by others (copied with another umask) is made private when opened
        os.chmod(db, 0o644)
        prepare_study(db, progress=None)
        assert db.stat().st_mode & 0o777 == 0o600
    finally:
        os.umask(old)


def _serve_logged(db, log: Path, *extra) -> tuple[subprocess.Popen, str]:
    """`autophoto study serve` with its output (request log included) in ``log``; its URL."""
    out = log.open("w")
    proc = subprocess.Popen([sys.executable, "-m", "autophoto.cli", "study", "serve", "--db", str(db), "--port", "0",
                             *extra, "--parent-pid", str(os.getpid())], stdout=out, stderr=subprocess.STDOUT,
                            text=True, cwd=ROOT, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    out.close()
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60:
        m = re.search(r"serving the study on (http://\S+)", log.read_text())
        if m:
            return proc, m.group(1)
        assert proc.poll() is None, log.read_text()
        time.sleep(0.1)
    proc.kill()
    raise AssertionError(f"no URL printed: {log.read_text()}")


@pytest.mark.slow
def test_the_access_log_shows_no_session_token(study_copy, tmp_path):
    log = tmp_path / "serve.log"
    proc, url = _serve_logged(study_copy, log)
    try:
        c = Client(url)
        tok = _start(c)
        assert c.call("GET", f"/s/{tok}")[0] == 200
        _, st = c.call("GET", f"/api/s/{tok}/next?t={tok}")
        assert c.call("POST", f"/api/s/{tok}/answer", {"position": 0, "item": st["item"]["id"], "answer": "left"})[0] == 200
        c.close()
    finally:
        proc.terminate()
        proc.wait(timeout=15)
    text = log.read_text()
    assert '"POST /api/s/<session>/answer HTTP/1.1" 200' in text and '"GET /s/<session> HTTP/1.1" 200' in text
    assert tok not in text and tok[:8] not in text


@pytest.mark.slow
def test_twenty_concurrent_simulated_participants_lose_no_judgement(study_copy, views):
    panel, v = views
    t0 = time.monotonic()
    people = simulate(study_copy, 20, concurrency=20, panel=panel, views=v, progress=None)
    took = time.monotonic() - t0
    assert len(people) == 20 and all(len(p["answers"]) == PHOTOS + 3 for p in people)
    con = sqlite3.connect(str(study_copy))
    rows = con.execute("SELECT p.token, j.position, j.item, j.answer FROM judgements j "
                       "JOIN participants p ON p.id = j.participant").fetchall()
    notes = [json.loads(r[0]) for r in con.execute("SELECT note FROM participants")]
    con.close()
    sent = {(p["token"], pos, item, ans) for p in people for pos, item, ans in p["answers"]}
    assert len(rows) == 20 * (PHOTOS + 3) and set(rows) == sent, f"{len(rows)} rows for {len(sent)} answers"
    assert sorted(n["index"] for n in notes) == list(range(20))  # the simulated study's participants 0-19
    assert took < 120


# ------------------------------------------------------------------------------ kill and resume
def _port(url: str) -> int:
    return int(url.rstrip("/").rsplit(":", 1)[1])


@pytest.mark.slow
def test_a_server_killed_mid_study_resumes_the_participant_where_they_were(study_copy):
    proc, url = spawn_server(["--db", str(study_copy), "--port", "0", "--quiet"])
    try:
        c = Client(url)
        tok = _start(c)
        answered = []
        _, st = c.call("GET", f"/api/s/{tok}/next")
        for ans in ("left", "tie", "right"):
            status, nxt = c.call("POST", f"/api/s/{tok}/answer", {"position": st["position"], "item": st["item"]["id"],
                                                                  "answer": ans, "response_ms": 1500})
            assert status == 200
            answered.append((st["position"], st["item"]["id"], ans))
            st = nxt
        c.close()
        os.kill(proc.pid, signal.SIGKILL)  # mid-study: the 4th pair is on screen
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    proc, url = spawn_server(["--db", str(study_copy), "--port", "0", "--quiet"])
    try:
        c = Client(url)
        status, again = c.call("GET", f"/api/s/{tok}/next")
        assert status == 200 and again["position"] == 3 and again["item"] == st["item"]  # where they were
        status, _ = c.call("POST", f"/api/s/{tok}/answer", {"position": 3, "item": again["item"]["id"], "answer": "tie"})
        assert status == 200
        c.close()
    finally:
        proc.terminate()
        proc.wait(timeout=15)
    con = sqlite3.connect(str(study_copy))
    rows = con.execute("SELECT position, item, answer, response_ms FROM judgements ORDER BY position").fetchall()
    con.close()
    assert rows[:3] == [(p, i, a, 1500) for p, i, a in answered] and rows[3][:3] == (3, again["item"]["id"], "tie")


_PARENT = """
import sys, time
sys.path.insert(0, {root!r})
from autophoto.evaluation.studyweb.server import spawn_server
proc, url = spawn_server(["--db", {db!r}, "--port", "0", "--quiet"])
print(proc.pid, url, flush=True)
time.sleep(600)
"""


@pytest.mark.slow
def test_the_server_dies_with_its_parent(study_copy):
    parent = subprocess.Popen([sys.executable, "-c", _PARENT.format(root=str(ROOT), db=str(study_copy))],
                              stdout=subprocess.PIPE, text=True)
    try:
        pid, url = parent.stdout.readline().split()
        pid = int(pid)
        socket.create_connection(("127.0.0.1", _port(url)), timeout=5).close()  # listening
        parent.kill()  # SIGKILL: no cleanup runs in the parent
        parent.wait(timeout=10)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 15:
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
        with pytest.raises(OSError):
            socket.create_connection(("127.0.0.1", _port(url)), timeout=2).close()
    finally:
        if parent.poll() is None:
            parent.kill()


# ------------------------------------------------------------------------------ the analysis
def _answer_all(db, c: Client, tok: str, choose, response_ms=1500) -> dict:
    """Answer every item of participant ``tok``: ``choose(sentinel, state)`` (which items are
    sentinels: from the plan in ``db``, the server's side); returns the last state."""
    kinds = None
    _, st = c.call("GET", f"/api/s/{tok}/next")
    while not st["done"]:
        if kinds is None:
            kinds = {step["item"]: step["kind"] for step in _plan(db, tok)}
        sentinel = kinds[st["item"]["id"]] == "sentinel"
        status, st = c.call("POST", f"/api/s/{tok}/answer", {"position": st["position"], "item": st["item"]["id"],
                                                             "answer": choose(sentinel, st), "response_ms": response_ms})
        assert status == 200
    return st


@pytest.mark.slow
def test_analyze_filters_on_the_sentinels_and_response_time_and_computes_the_simulated_studys_statistics(study_copy):
    with InProcessServer(make_app(study_copy)) as s:
        c = Client(s.url)
        good = _start(c)  # ties on sentinels, prefers the left photo
        _answer_all(study_copy, c, good, lambda sentinel, st: "tie" if sentinel else "left")
        careless = _start(c)  # says 'left' to everything: fails the sentinels
        _answer_all(study_copy, c, careless, lambda sentinel, st: "left")
        fast = _start(c)  # passes the sentinels but answers in 0.2 s
        _answer_all(study_copy, c, fast, lambda sentinel, st: "tie" if sentinel else "right", response_ms=200)
        partial = _start(c)  # has not finished
        _, st = c.call("GET", f"/api/s/{partial}/next")
        c.call("POST", f"/api/s/{partial}/answer", {"position": 0, "item": st["item"]["id"], "answer": "left"})
        c.close()
    res = analyze(study_copy)
    assert res["n_participants"] == 3 and res["n_incomplete"] == 1
    assert res["n_kept"] == 1 and res["n_dropped"] == 1 and res["n_dropped_time"] == 1
    con = sqlite3.connect(str(study_copy))
    scores = [r[0] for r in con.execute("SELECT j.score FROM judgements j JOIN participants p ON p.id = j.participant "
                                        "WHERE p.token = ? AND j.kind = 'pair'", (good,))]
    con.close()
    assert len(scores) == PHOTOS and set(scores) <= {0.0, 1.0}
    want = preference_stats(scores)  # the simulated study's statistics of the kept judgements
    assert {k: res[k] for k in want} == want
    # the paper's filter off: the fast participant counts too
    assert analyze(study_copy, min_median_ms=0)["n_kept"] == 2
    assert analyze(study_copy, include_partial=True)["n_participants"] == 4
    text = judgements_csv(res).splitlines()
    assert text[0].startswith("participant,participant_kind,kept,position") and len(text) == 1 + 3 * (PHOTOS + 3) + 1


def test_analyze_per_method(tmp_path):
    db = tmp_path / "two.sqlite"
    prepare_study(db, fake_results(), write_results(tmp_path / "T2.json"), methods=["autophoto", "imitation"],
                  photos=2, photo_size=SIZE, progress=None)
    with InProcessServer(make_app(db)) as s:
        c = Client(s.url)
        for _ in range(2):
            _answer_all(db, c, _start(c), lambda sentinel, st: "tie" if sentinel else "left")
        c.close()
    res = analyze(db)
    assert set(res["per_method"]) == {"autophoto", "imitation"}
    assert sum(m["n_judgements"] for m in res["per_method"].values()) == res["n_judgements"] == 2 * 4



def test_the_web_study_in_one_call_makes_fills_and_analyses_a_study_quietly(tmp_path, capsys):
    """simulated_web_study (notebook 05's one call): results saved, a study made, simulated
    participants through a server of this process, the analysis; nothing printed; a second call
    adds participants to the same study, and other results are refused for that folder."""
    from autophoto.evaluation.studyweb.simulation import simulated_web_study

    folder = tmp_path / "web"
    res = simulated_web_study(fake_results(), 3, folder=folder, photos=PHOTOS, photo_size=SIZE)
    assert capsys.readouterr().out == ""
    assert Path(res["folder"]) == folder and (folder / "study.sqlite").is_file() and (folder / "T2.json").is_file()
    assert res["n_participants"] == res["n_simulated"] == 3 and res["n_pairs"] == PHOTOS
    assert res["n_judgements"] == PHOTOS * res["n_kept"] and res["n_kept"] + res["n_dropped"] == 3
    again = simulated_web_study(fake_results(), 2, folder=folder, photos=PHOTOS, photo_size=SIZE)
    assert again["n_participants"] == 5
    other = fake_results()
    other["episodes"]["autophoto"] = other["episodes"]["imitation"]
    with pytest.raises(ValueError, match="other results"):
        simulated_web_study(other, 1, folder=folder, photos=PHOTOS, photo_size=SIZE)
    assert analyze(folder / "study.sqlite")["n_participants"] == 5
    fresh = simulated_web_study(fake_results(), 1, photos=2, photo_size=SIZE)
    try:
        assert Path(fresh["folder"]).name.startswith("autophoto-study-") and fresh["n_pairs"] == 2
    finally:
        shutil.rmtree(fresh["folder"])

@pytest.mark.slow
def test_through_http_a_noiseless_panel_reproduces_the_simulated_study_exactly(study_copy, views):
    """The same pairs, participants (raters), views, scoring and statistics: with a noiseless panel
    and no careless participants the web path's result IS the simulated study's."""
    from autophoto.aesthetics.rater import Panel
    from autophoto.evaluation.study import preference_study

    _, v = views
    panel = Panel(compare_noise=0.0)
    sim = preference_study(pairs_from_records(fake_results()["episodes"]["autophoto"], n=PHOTOS, seed=0),
                           panel=panel, n_participants=12, seed=0, careless_rate=0.0)
    simulate(study_copy, 12, panel=panel, careless_rate=0.0, views=v, progress=None)
    web = analyze(study_copy)
    keys = ("mean", "se", "n_judgements", "n_kept", "counts", "t", "p", "p_greater")
    assert {k: web[k] for k in keys} == {k: sim[k] for k in keys}


@pytest.mark.slow
def test_analyze_of_a_simulated_database_reproduces_the_simulated_study(tmp_path, capsys):
    """`autophoto study simulate` + `analyze` against `autophoto study` (46 participants, 40 %
    careless, the default noisy panel) on the same 10 pairs: two runs of one experiment with the
    same participants, their orders, placements and judgement noise drawn apart. The preferences
    agree within the standard error of their difference (2 sigma: statistically the same)."""
    from autophoto.evaluation.study import preference_study

    n, photos = 46, 10
    res_path = write_results(tmp_path / "T2-10.json")
    sim = preference_study(pairs_from_records(fake_results()["episodes"]["autophoto"], n=photos, seed=0),
                           n_participants=n, seed=0)
    db = tmp_path / "sim.sqlite"
    assert main(["study", "simulate", "--results", str(res_path), "--db", str(db), "--photos", str(photos),
                 "--photo-size", str(SIZE), "--participants", str(n), "--concurrency", "1"]) == 0
    assert main(["study", "analyze", "--db", str(db), "--json", str(tmp_path / "a.json")]) == 0
    web = json.loads((tmp_path / "a.json").read_text())
    out = capsys.readouterr().out
    assert "preference score" in out and web["n_simulated"] == n
    assert web["n_participants"] == n and web["n_judgements"] == photos * web["n_kept"]
    assert abs(web["n_kept"] - sim["n_kept"]) <= 3  # the same participants: only careless luck differs
    both = (sim["se"] ** 2 + web["se"] ** 2) ** 0.5
    assert abs(web["mean"] - sim["mean"]) <= 2 * both, (web["mean"], sim["mean"], sim["se"], web["se"])
    assert web["mean"] > 0.5 + 2 * web["se"] and sim["mean"] > 0.5 + 2 * sim["se"]  # both see the preference


# ------------------------------------------------------------------------------ the command line
def _error(argv, capsys) -> str:
    capsys.readouterr()
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    return err


def test_cli_both_forms_of_study_parse(tmp_path):
    from autophoto.cli import parse_command
    from autophoto.cli.study import Study
    from autophoto.cli.studyweb import Analyze, Serve, Simulate

    a = parse_command(["study", "--results", "r.json", "--photos", "3"])
    assert type(a) is Study and a.photos == 3
    a = parse_command(["study", "serve", "--results", "r.json", "--db", "s.sqlite", "--photos", "3"])
    assert type(a) is Serve and a.photos == 3 and a.host == "127.0.0.1"
    a = parse_command(["study", "analyze", "--db", "s.sqlite"])
    assert type(a) is Analyze and a.min_median_s == 1.0
    a = parse_command(["study", "simulate", "--db", "s.sqlite", "--participants", "5"])
    assert type(a) is Simulate and a.participants == 5 and a.careless_rate == 0.4


@pytest.mark.parametrize("argv, flag", [
    (["study", "serve", "--db", "x.sqlite", "--photos", "0"], "--photos"),
    (["study", "serve", "--db", "x.sqlite", "--photos", "100000"], "--photos"),
    (["study", "serve", "--db", "x.sqlite", "--photo-size", "4"], "--photo-size"),
    (["study", "serve", "--db", "x.sqlite", "--port", "70000"], "--port"),
    (["study", "simulate", "--db", "x.sqlite", "--participants", "0"], "--participants"),
    (["study", "simulate", "--db", "x.sqlite", "--careless-rate", "2"], "--careless-rate"),
    (["study", "analyze", "--db", "x.sqlite", "--min-median-s", "-1"], "--min-median-s"),
])
def test_cli_ranges(argv, flag, capsys):
    assert main(argv) == 2 and f"{flag}: must be" in capsys.readouterr().err


def test_cli_refuses_bad_inputs_before_any_work(tmp_path, capsys, study_copy):
    empty = tmp_path / "empty.json"
    empty.write_text(json.dumps({"config": {"scenes": [["lofts", 2000]]}, "episodes": {"autophoto": []}}))
    db = tmp_path / "new.sqlite"
    err = _error(["study", "serve", "--results", str(empty), "--db", str(db)], capsys)
    assert "episodes of 'autophoto': must not be empty" in err and not db.exists()
    assert not images_dir(db).exists()
    err = _error(["study", "serve", "--db", str(db)], capsys)
    assert "no study database there; give --results" in err
    err = _error(["study", "serve", "--results", str(tmp_path / "T2.json"), "--db", str(db), "--methods", "nope"], capsys)
    assert "holds no episodes of 'nope'" in err
    garbage = tmp_path / "garbage.sqlite"
    garbage.write_text("not a database")
    assert "not a study database" in _error(["study", "analyze", "--db", str(garbage)], capsys)
    assert "no study database there" in _error(["study", "analyze", "--db", str(tmp_path / "none.sqlite")], capsys)
    # another results file for an existing database: refused, nothing changed
    before = study_copy.read_bytes()
    other = tmp_path / "other.json"
    res = fake_results()
    res["episodes"]["autophoto"] = res["episodes"]["autophoto"][1:]
    other.write_text(json.dumps(res))
    err = _error(["study", "serve", "--results", str(other), "--db", str(study_copy), "--port", "0"], capsys)
    assert "results_sha256" in err and "never overwritten" in err and study_copy.read_bytes() == before
    # the word right after `study`
    err = _error(["study", "--photos", "3", "analyze", "--db", str(study_copy)], capsys)
    assert "put `analyze` right after `study`" in err
    # a port in use: said before any photograph is rendered
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen(1)
    try:
        err = _error(["study", "serve", "--results", str(tmp_path / "T2.json"), "--db", str(db),
                      "--port", str(busy.getsockname()[1])], capsys)
    finally:
        busy.close()
    assert "is in use; give another --port" in err and not db.exists()


def test_cli_analyze_writes_json_and_csv(study_copy, tmp_path, capsys):
    with InProcessServer(make_app(study_copy)) as s:
        c = Client(s.url)
        _answer_all(study_copy, c, _start(c), lambda sentinel, st: "tie" if sentinel else "left")
        c.close()
    assert main(["study", "analyze", "--db", str(study_copy), "--json", str(tmp_path / "a.json"),
                 "--csv", str(tmp_path / "a.csv")]) == 0
    out = capsys.readouterr().out
    assert "preference score" in out and "over 4 judgements from 1 of 1 participants" in out
    got = json.loads((tmp_path / "a.json").read_text())
    assert got["n_kept"] == 1 and "judgements" not in got
    assert len((tmp_path / "a.csv").read_text().splitlines()) == 1 + PHOTOS + 3


@pytest.mark.slow
def test_cli_serve_warns_when_opened_beyond_loopback(study_copy):
    proc = subprocess.Popen([sys.executable, "-m", "autophoto.cli", "study", "serve", "--db", str(study_copy),
                             "--host", "0.0.0.0", "--port", "0", "--quiet", "--parent-pid", str(os.getpid())],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        line = proc.stdout.readline()
        assert "serving the study on http://127.0.0.1:" in line
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=15)
    assert "warning: --host 0.0.0.0" in err and "anyone on the network" in err


def test_cli_analyze_lists_completion_codes_and_finds_a_participant_by_code(study_copy, capsys):
    codes = {}
    with InProcessServer(make_app(study_copy)) as s:
        c = Client(s.url)
        for _ in range(2):
            tok = _start(c)
            last = _answer_all(study_copy, c, tok, lambda sentinel, st: "tie" if sentinel else "left")
            codes[tok] = last["code"]
        _start(c)  # one who has not finished: no code
        c.close()
    assert len(set(codes.values())) == 2
    assert all(re.fullmatch(r"[A-Z2-9]{8}", code) and code not in tok for tok, code in codes.items())
    capsys.readouterr()
    assert main(["study", "analyze", "--db", str(study_copy), "--codes"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == list(codes.values())
    assert all(f"participant {i + 1} (person)" in line and line.endswith("kept") for i, line in enumerate(lines))
    second = list(codes.values())[1]
    assert main(["study", "analyze", "--db", str(study_copy), "--code", f"{second[:4].lower()}-{second[4:]}"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(second) and "participant 2 (person)" in out and len(out.splitlines()) == 1
    err = _error(["study", "analyze", "--db", str(study_copy), "--code", "NOPE2345"], capsys)
    assert "--code NOPE2345: no participant" in err and len(err.strip().splitlines()) == 1


def test_cli_analyze_of_an_empty_study_says_no_participants_yet(study_copy, tmp_path, capsys):
    capsys.readouterr()
    assert main(["study", "analyze", "--db", str(study_copy), "--json", str(tmp_path / "a.json")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("no participants yet") and "nan" not in out.lower() and "failed" not in out
    assert json.loads((tmp_path / "a.json").read_text())["n_participants"] == 0
    with InProcessServer(make_app(study_copy)) as s:  # one who started, none finished
        c = Client(s.url)
        _start(c)
        c.close()
    assert main(["study", "analyze", "--db", str(study_copy)]) == 0
    assert capsys.readouterr().out.startswith("no participants yet (1 started, none has finished)")
    assert main(["study", "analyze", "--db", str(study_copy), "--codes"]) == 0
    assert "no participant has finished" in capsys.readouterr().out


@pytest.mark.slow
def test_cli_serve_on_localhost_gives_no_network_warning_and_prints_the_new_participant_link(study_copy, tmp_path):
    log = tmp_path / "serve.log"
    proc, url = _serve_logged(study_copy, log, "--host", "localhost", "--quiet")
    try:
        time.sleep(0.3)
        text = log.read_text()
    finally:
        proc.terminate()
        proc.wait(timeout=15)
    assert "warning" not in text and f"open {url}new" in text, text
