"""The published notebook pages (docs/notebooks/, written by `make docs`): one for every notebook,
each executed in full mode from its notebook's current source (so a source edited since its page
was built fails here: rebuild it with `make docs DOCS_ARGS="--only NN"`), with no view that
needed the live server of the run that made it, every meshcat viewer and local image it points
at present, small enough to keep in git, and linked from the README's notebook table."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGES = ROOT / "docs" / "notebooks"
MAX_PAGE_MB = 8


SOURCES = sorted((ROOT / "notebooks" / "src").glob("*.py"))  # as tools/docs.py notebook_sources lists them


@pytest.mark.parametrize("src", SOURCES, ids=lambda s: s.stem)
def test_each_notebook_has_a_full_mode_page_of_its_current_source(docs, src):  # noqa: F811
    page = PAGES / f"{src.stem}.html"
    assert page.is_file(), f"{page} missing: make docs DOCS_ARGS=\"--only {src.stem[:2]}\""
    assert docs.page_mode(page) == "full", f"{page}: not a full-mode page"
    assert docs.page_source(page) == docs.source_sha256(src), (
        f"{page} was executed from another version of {src.relative_to(ROOT)}: rebuild it with "
        f"make docs DOCS_ARGS=\"--only {src.stem[:2]}\"")
    text = page.read_text(encoding="utf-8")
    assert page.stat().st_size < MAX_PAGE_MB * 1e6, f"{page}: {page.stat().st_size / 1e6:.1f} MB"
    assert not docs.LIVE_VIEW.search(text), f"{page} shows a view of a live server that is gone"
    assert "Traceback (most recent call last)" not in text, f"{page} holds an error"
    for js in re.findall(r"_static/(meshcat-[0-9a-f]{12}\.js)", text):
        assert (PAGES / "_static" / js).is_file(), js
    for img in re.findall(r'<img\s[^>]*?src="([^"]+)"', text):
        if not img.startswith(("data:", "http://", "https://")):
            assert (PAGES / img).resolve().is_file(), img
    assert "quick mode: True" not in text  # the notebooks print their mode


def test_nothing_else_is_published_and_no_viewer_is_orphaned():
    names = {p.stem for p in PAGES.glob("*.html")}
    assert names == {s.stem for s in SOURCES}
    used = {js for p in PAGES.glob("*.html") for js in re.findall(r"_static/(meshcat-[0-9a-f]{12}\.js)", p.read_text())}
    assert {p.name for p in (PAGES / "_static").glob("*")} == used | {"mathjax"}  # and the local MathJax


def test_the_readme_links_every_published_page():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    table = readme[readme.index("## Notebooks"):readme.index("\n## ", readme.index("## Notebooks") + 5)]
    for src in SOURCES:
        assert f"](docs/notebooks/{src.stem}.html)" in table, src.stem
