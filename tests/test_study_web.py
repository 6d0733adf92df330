"""The preference study with people (evaluation/studyweb, `autophoto study serve | simulate | analyze`):
the database, the HTTP endpoints and what they refuse, concurrency, a server SIGKILLed mid-study,
the analysis (the simulated study's statistics) and the command line. The real-browser sessions
are in test_study_web_browser.py."""

from __future__ import annotations

import json
import os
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

ROOT = Path(__file__).resolve().parents[1]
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
    assert meta["n_pairs"] == PHOTOS and meta["photos"] == PHOTOS and meta["world"] == 1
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


def test_study_pairs_of_several_methods_and_the_world_of_the_results(tmp_path):
    pairs = study_pairs(fake_results(), ["autophoto", "imitation"], 3, 0)
    assert [p["method"] for p in pairs] == ["autophoto"] * 3 + ["imitation"] * 3
    meta = prepare_study(tmp_path / "w2.sqlite", fake_results(world=2), write_results(tmp_path / "w2.json", 2),
                         photos=1, photo_size=SIZE, progress=None)
    assert meta["world"] == 2  # rendered in the world the evaluation's scenes were built in


# ------------------------------------------------------------------------------ the endpoints
def _start(c: Client) -> str:
    status, r = c.call("POST", "/api/start", {"consent": True})
    assert status == 201, r
    return r["token"]


def test_a_participant_sees_every_pair_and_three_sentinels_in_its_own_order(study_copy):
    with InProcessServer(make_app(study_copy)) as s:
        c = Client(s.url)
        plans = []
        for _ in range(3):
            tok = _start(c)
            status, st = c.call("GET", f"/api/s/{tok}/next")
            seen = []
            while not st["done"]:
                assert st["total"] == PHOTOS + 3
                seen.append((st["item"]["id"], st["item"]["left"], st["item"]["right"]))
                status, st = c.call("POST", f"/api/s/{tok}/answer",
                                    {"position": st["position"], "item": st["item"]["id"], "answer": "left"})
                assert status == 200, st
            plans.append(seen)
        c.close()
    for seen in plans:
        ids = [i for i, _, _ in seen]
        assert sorted(ids) == sorted([f"p{j}" for j in range(PHOTOS)] + ["s0", "s1", "s2"])
        assert all((left == right) == i.startswith("s") for i, left, right in seen)  # sentinels: one image twice
    assert len({tuple(i for i, _, _ in p) for p in plans}) > 1  # a random order per participant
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
        other = next(f"p{j}" for j in range(PHOTOS) if f"p{j}" not in (first, st["item"]["id"]))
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
def _answer_all(c: Client, tok: str, choose, response_ms=1500) -> None:
    _, st = c.call("GET", f"/api/s/{tok}/next")
    while not st["done"]:
        sentinel = st["item"]["left"] == st["item"]["right"]
        status, st = c.call("POST", f"/api/s/{tok}/answer", {"position": st["position"], "item": st["item"]["id"],
                                                             "answer": choose(sentinel, st), "response_ms": response_ms})
        assert status == 200


@pytest.mark.slow
def test_analyze_filters_on_the_sentinels_and_response_time_and_computes_the_simulated_studys_statistics(study_copy):
    with InProcessServer(make_app(study_copy)) as s:
        c = Client(s.url)
        good = _start(c)  # ties on sentinels, prefers the left photo
        _answer_all(c, good, lambda sentinel, st: "tie" if sentinel else "left")
        careless = _start(c)  # says 'left' to everything: fails the sentinels
        _answer_all(c, careless, lambda sentinel, st: "left")
        fast = _start(c)  # passes the sentinels but answers in 0.2 s
        _answer_all(c, fast, lambda sentinel, st: "tie" if sentinel else "right", response_ms=200)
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
            _answer_all(c, _start(c), lambda sentinel, st: "tie" if sentinel else "left")
        c.close()
    res = analyze(db)
    assert set(res["per_method"]) == {"autophoto", "imitation"}
    assert sum(m["n_judgements"] for m in res["per_method"].values()) == res["n_judgements"] == 2 * 4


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
    from autophoto.cli import build_parser

    p = build_parser()
    a = p.parse_args(["study", "--results", "r.json", "--photos", "3"])
    assert a.study_command is None and a.photos == 3 and a.fn.__name__ == "cmd_study"
    a = p.parse_args(["study", "serve", "--results", "r.json", "--db", "s.sqlite", "--photos", "3"])
    assert a.study_command == "serve" and a.photos == 3 and a.host == "127.0.0.1" and a.fn.__name__ == "cmd_study_serve"
    a = p.parse_args(["study", "analyze", "--db", "s.sqlite"])
    assert a.fn.__name__ == "cmd_study_analyze" and a.min_median_s == 1.0
    a = p.parse_args(["study", "simulate", "--db", "s.sqlite", "--participants", "5"])
    assert a.fn.__name__ == "cmd_study_simulate" and a.participants == 5 and a.careless_rate == 0.4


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
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and flag in capsys.readouterr().err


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
        _answer_all(c, _start(c), lambda sentinel, st: "tie" if sentinel else "left")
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
