"""The published notebook pages typeset their formulas without a connection: MathJax comes from
the copy under ``docs/notebooks/_static/mathjax``, never a CDN, and a page opened in headless
chromium with every network request refused shows typeset maths, not TeX source."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PUBLISHED = ROOT / "docs" / "notebooks"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# offline: no proxy answers and no name resolves, so any request for a remote file fails
OFFLINE = ["--proxy-server=127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND"]
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--allow-file-access-from-files", "--virtual-time-budget=30000"]




def _pages():
    return sorted(PUBLISHED.glob("*.html"))


def test_every_published_page_loads_the_local_mathjax(docs):
    assert _pages()
    script = PUBLISHED / "_static" / "mathjax" / docs.MATHJAX_SCRIPT
    assert script.is_file() and (script.parent / "output" / "chtml" / "fonts" / "woff-v2").is_dir()
    for page in _pages():
        text = page.read_text(encoding="utf-8")
        assert not re.search(r"<script[^>]+src=\"https?://[^\"]*mathjax", text, re.I), page.name
        srcs = re.findall(r"<script[^>]+src=\"([^\"]*mathjax[^\"]*)\"", text, re.I)
        assert srcs == [f"_static/mathjax/{docs.MATHJAX_SCRIPT}"], (page.name, srcs)
        assert (page.parent / srcs[0]).is_file()


def test_local_mathjax_replaces_nbconvert_s_cdn_block_once(docs):
    page = ("<head><!-- Load mathjax -->\n<script src=\"https://cdnjs.cloudflare.com/ajax/libs/mathjax/2.7.7/"
            "latest.js?config=TeX-AMS_CHTML-full,Safe\"> </script>\n<script type=\"text/x-mathjax-config\">"
            "MathJax.Hub.Config({});</script>\n<!-- End of mathjax configuration --></head><body>$x$</body>")
    out = docs.local_mathjax(page)
    assert "cdnjs" not in out and "MathJax.Hub" not in out
    assert f'src="_static/mathjax/{docs.MATHJAX_SCRIPT}"' in out and out.endswith("<body>$x$</body>")
    assert docs.local_mathjax(out) == out  # idempotent
    assert docs.local_mathjax("<p>no maths</p>") == "<p>no maths</p>"


def _rendered_text(dom: str) -> str:
    """The text a reader sees: the DOM less scripts, styles and code."""
    body = re.sub(r"<(script|style|pre|code)\b.*?</\1>", "", dom, flags=re.S | re.I)
    return re.sub(r"<[^>]+>", "", body)


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH: `apt-get install chromium` (make test installs "
                    "it where apt runs as root)")
@pytest.mark.parametrize("name", ["03_reward_shaping.html", "04_ppo_lstm_training.html"])
def test_a_page_opened_offline_shows_typeset_formulas(name, tmp_path):
    page = PUBLISHED / name
    source = page.read_text(encoding="utf-8")
    display = source.count("$$") // 2
    assert display >= 2, "the page should hold display formulas to check"
    dom = subprocess.run([CHROMIUM, *FLAGS, *OFFLINE, f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom",
                          page.as_uri()], capture_output=True, text=True, timeout=180).stdout
    typeset = dom.count("<mjx-container")
    assert typeset >= display, f"{name}: {typeset} typeset formulas for {display} display formulas in the page"
    assert "$$" not in _rendered_text(dom), f"{name}: TeX source left untypeset"
    shot = tmp_path / "page.png"
    subprocess.run([CHROMIUM, *FLAGS, *OFFLINE, f"--user-data-dir={tmp_path / 'profile2'}", f"--screenshot={shot}",
                    "--window-size=1000,1400", page.as_uri()], capture_output=True, timeout=180)
    assert shot.is_file() and shot.stat().st_size > 10_000
