"""The study page in a real browser (Debian's headless chromium driven by playwright): one
participant takes the study by keyboard (closing the tab half-way and coming back), another by
clicks, and the database holds exactly their answers. `make test` installs chromium where apt is
available; elsewhere these tests say why they skip."""

from __future__ import annotations

import shutil
import sqlite3

import pytest
from test_study_web import PHOTOS, study_copy, template  # noqa: F401 - fixtures

from autophoto.evaluation.studyweb.app import make_app
from autophoto.evaluation.studyweb.server import InProcessServer

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH: `make test` installs it (apt-get install "
                                                "chromium) to take the study page in a real browser"),
]
KEYS = {"left": "ArrowLeft", "right": "ArrowRight", "tie": "ArrowDown"}


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed: `make install` "
                                                                 "installs it from environment.txt")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
        yield b
        b.close()


def _wait_ready(page, position: int) -> None:
    """Until the page shows item ``position`` with both photos decoded (or says it is done)."""
    page.wait_for_function(
        "p => (document.body.dataset.state === 'ready' && document.body.dataset.position === String(p))"
        " || document.body.dataset.state === 'done'", arg=position, timeout=30_000)


def _rows(db, token: str) -> list[tuple]:
    con = sqlite3.connect(str(db))
    try:
        return con.execute("SELECT j.position, j.item, j.answer, j.response_ms FROM judgements j JOIN participants p "
                           "ON p.id = j.participant WHERE p.token = ? ORDER BY j.position", (token,)).fetchall()
    finally:
        con.close()


def _plan_items(db, token: str) -> list[str]:
    import json

    con = sqlite3.connect(str(db))
    try:
        plan = json.loads(con.execute("SELECT plan FROM participants WHERE token = ?", (token,)).fetchone()[0])
    finally:
        con.close()
    return [s["item"] for s in plan]


def test_a_participant_takes_the_study_by_keyboard_and_resumes_after_closing_the_tab(browser, study_copy):  # noqa: F811
    total = PHOTOS + 3
    script = ["left", "right", "tie", "s", "left", "right", "tie"][:total]  # 's' answers 'same' too
    with InProcessServer(make_app(study_copy)) as server:
        context = browser.new_context(viewport={"width": 1100, "height": 700})
        page = context.new_page()
        page.goto(server.url)
        page.keyboard.press("Tab")  # the consent checkbox
        page.keyboard.press("Space")
        page.keyboard.press("Tab")  # the start button
        page.keyboard.press("Enter")
        page.wait_for_url("**/s/*")
        token = page.url.rstrip("/").rsplit("/", 1)[1]
        for k, choice in enumerate(script):
            if k == 3:  # close the tab half-way and come back to the start page: the cookie resumes it
                page.close()
                page = context.new_page()
                page.goto(server.url)
                page.wait_for_url(f"**/s/{token}")
            _wait_ready(page, k)
            assert page.locator("#progress").evaluate("e => [e.value, e.max]") == [k, total]
            page.keyboard.press(KEYS.get(choice, choice))
        _wait_ready(page, total)
        assert page.locator("#done").is_visible() and page.locator("#progress-text").inner_text() == f"{total} / {total}"
        context.close()
    rows = _rows(study_copy, token)
    want = ["tie" if c == "s" else c for c in script]
    assert [(r[0], r[2]) for r in rows] == list(enumerate(want))  # exactly the keys pressed, in order
    assert [r[1] for r in rows] == _plan_items(study_copy, token)  # on the items shown
    assert all(r[3] is not None and r[3] >= 0 for r in rows)  # the page measured each response time


def test_a_participant_takes_the_study_by_clicks(browser, study_copy):  # noqa: F811
    total = PHOTOS + 3
    script = ["right", "right", "tie", "left", "tie", "left", "right"][:total]
    with InProcessServer(make_app(study_copy)) as server:
        context = browser.new_context(viewport={"width": 1100, "height": 700})
        page = context.new_page()
        page.goto(server.url)
        assert page.locator("#start").is_disabled()  # no study without consent
        page.locator("#agree").click()
        page.locator("#start").click()
        page.wait_for_url("**/s/*")
        token = page.url.rstrip("/").rsplit("/", 1)[1]
        for k, choice in enumerate(script):
            _wait_ready(page, k)
            left, right = page.locator("#left").get_attribute("src"), page.locator("#right").get_attribute("src")
            assert left.startswith("/img/") and right.startswith("/img/")
            page.locator(f"#answer-{choice}").click()
        _wait_ready(page, total)
        assert page.locator("#done").is_visible()
        context.close()
    rows = _rows(study_copy, token)
    assert [(r[0], r[2]) for r in rows] == list(enumerate(script))
    assert [r[1] for r in rows] == _plan_items(study_copy, token)
    con = sqlite3.connect(str(study_copy))
    assert con.execute("SELECT COUNT(*) FROM participants").fetchone()[0] == 1
    con.close()


def _consent_and_start(page, url: str) -> str:
    """From the study's address: the consent page (not someone's study or "Thank you!"), then start; the token."""
    page.goto(url)
    assert page.url == url and page.locator("#consent-page").count() == 1, page.url
    page.locator("#agree").click()
    page.locator("#start").click()
    page.wait_for_url("**/s/*")
    return page.url.rstrip("/").rsplit("/", 1)[1]


def test_the_next_person_at_the_same_browser_is_a_new_participant(browser, study_copy):  # noqa: F811
    total = PHOTOS + 3
    with InProcessServer(make_app(study_copy)) as server:
        context = browser.new_context(viewport={"width": 1100, "height": 700})
        page = context.new_page()
        tokens, codes = [], []
        for _ in range(2):  # two people one after the other, each to the end
            tokens.append(_consent_and_start(page, server.url))
            for k in range(total):
                _wait_ready(page, k)
                page.keyboard.press("ArrowDown")
            _wait_ready(page, total)
            codes.append(page.locator("#code").inner_text())
        # a third leaves half-way; the experimenter opens the new-participant link for a fourth
        tokens.append(_consent_and_start(page, server.url))
        _wait_ready(page, 0)
        page.keyboard.press("ArrowLeft")
        _wait_ready(page, 1)
        page.goto(server.url + "new")
        assert page.url == server.url and page.locator("#consent-page").count() == 1
        tokens.append(_consent_and_start(page, server.url))
        context.close()
    assert len(set(tokens)) == 4 and len(set(codes)) == 2
    con = sqlite3.connect(str(study_copy))
    try:
        stored = [r[0] for r in con.execute("SELECT code FROM participants ORDER BY id")]
        answered = [r[0] for r in con.execute("SELECT COUNT(j.id) FROM participants p LEFT JOIN judgements j "
                                              "ON j.participant = p.id GROUP BY p.id ORDER BY p.id")]
    finally:
        con.close()
    assert stored == codes + [None, None] and answered == [total, total, 1, 0]
