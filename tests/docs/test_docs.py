"""`make docs` (tools/docs.py): the API reference holds the public modules (no private one) with
their docstrings, importing them for it starts nothing, the index links every notebook, every docs
page and the API with relative links, the docs pages build alone (--pages-only, a second) into
pages that read offline, with every link and heading they point at present and the generated
reference of every command, and a notebook page is built from its source (executed), kept while
fresh, rebuilt when its source or the package changes, and never left half-written by a failing
cell, whose error names the notebook, the cell and its line."""

from __future__ import annotations

import ast
import html
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")




def _build(tmp_path_factory, option: str, timeout: int):
    """``tools/docs.py OPTION`` into a fresh folder."""
    out = tmp_path_factory.mktemp(option.strip("-"))
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "docs.py"), option, "--out", str(out)],
                       capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return out


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """``tools/docs.py --api-only`` into a fresh folder (pdoc over the whole package, ~20 s)."""
    return _build(tmp_path_factory, "--api-only", 600)


def text_of(page: Path) -> str:
    """A page's text: tags dropped, entities decoded, whitespace collapsed."""
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", page.read_text(encoding="utf-8"))).split())


def first_line(path: Path, name: str | None = None) -> str:
    """The first line of a module's docstring (or of its class or function ``name``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    node = tree if name is None else next(n for n in tree.body if getattr(n, "name", None) == name)
    return ast.get_docstring(node).splitlines()[0].strip()


def readme_opening() -> str:
    """The README's first words of prose (up to its first markup)."""
    line = next(x for x in (ROOT / "README.md").read_text(encoding="utf-8").splitlines() if x and x[0].isalpha())
    return re.split(r"[*`\[]", line)[0].strip()


def hrefs(page: Path) -> list[str]:
    return re.findall(r'<a\s[^>]*href="([^"]+)"', page.read_text(encoding="utf-8"))


def test_public_modules_leave_private_ones_out(docs):
    mods = docs.public_modules()
    assert mods[0] == "autophoto"
    for name in ("autophoto.env", "autophoto.env.photo_env", "autophoto.evaluation.protocol",
                 "autophoto.evaluation.studyweb.app", "autophoto.world.textures.art", "autophoto.cli"):
        assert name in mods, name
    assert not [m for m in mods if any(part.startswith("_") for part in m.split("."))]
    for m in mods:  # each is a file of the package
        rel = Path(*m.split("."))
        assert (ROOT / rel).with_suffix(".py").is_file() or (ROOT / rel / "__init__.py").is_file(), m


@pytest.mark.slow
def test_api_reference_has_the_public_modules_and_their_docstrings(site):
    api = site / "api"
    protocol = api / "autophoto" / "evaluation" / "protocol.html"
    env, photo_env = api / "autophoto" / "env.html", api / "autophoto" / "env" / "photo_env.html"
    for page in (api / "index.html", api / "autophoto.html", env, photo_env, protocol):
        assert page.is_file(), page
    text = text_of(protocol)
    assert first_line(ROOT / "autophoto/evaluation/protocol.py") in text
    assert first_line(ROOT / "autophoto/evaluation/protocol.py", "PerViewScorer") in text
    assert 'id="evaluate"' in protocol.read_text(encoding="utf-8")
    # a lazy public name is documented on its package's page; the package lists its submodules
    doc = first_line(ROOT / "autophoto/env/photo_env.py", "AutoPhotoEnv")
    assert doc in text_of(env) and doc in text_of(photo_env)
    assert "env/photo_env.html" in hrefs(env) and "../index.html" in hrefs(api / "autophoto.html")
    pages = [p.relative_to(api) for p in api.rglob("*.html")]
    assert len(pages) >= 60
    assert not [p for p in pages if any(part.startswith("_") for part in p.parts)]
    for page in (protocol, env, api / "autophoto" / "runtime" / "body.html"):
        body = page.read_text(encoding="utf-8")
        assert "<code>~" not in body, page  # :class:`~a.b.C` is linked as a.b.C
        assert not [h for h in hrefs(page) if h.startswith(("/", "file:"))], page


@pytest.mark.slow
def test_importing_every_public_module_starts_nothing(docs):
    """What pdoc does to document the package (import each module, read each public name)
    leaves no thread, child process, socket or OpenGL context behind."""
    code = ("import importlib, sys, threading, psutil\n"
            f"sys.path.insert(0, {str(ROOT / 'tools')!r})\n"
            "import docs\n"
            "for m in docs.public_modules():\n"
            "    mod = importlib.import_module(m)\n"
            "    [getattr(mod, n) for n in getattr(mod, '__all__', ())]\n"
            "p = psutil.Process()\n"
            "print(len(threading.enumerate()), len(p.children(recursive=True)), len(p.net_connections()),\n"
            "      'OpenGL' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.split() == ["1", "0", "0", "False"], r.stdout


def test_the_index_links_every_notebook_every_page_and_the_api(docs, tmp_path):
    sources = docs.notebook_sources()
    assert [s.stem[:2] for s in sources] == [f"{i:02d}" for i in range(1, len(sources) + 1)]
    for src in sources[:-1]:  # every page but the last one is built
        docs.page_of(src, tmp_path).parent.mkdir(parents=True, exist_ok=True)
        docs.page_of(src, tmp_path).write_text("<html></html>\n<!-- autophoto-docs mode=quick -->\n")
    (tmp_path / "api" / "autophoto").mkdir(parents=True)
    (tmp_path / "api" / "autophoto.html").write_text("")
    (tmp_path / "api" / "autophoto" / "env.html").write_text("")
    index = docs.build_index(tmp_path, sources)
    head = index.read_text(encoding="utf-8").split("<hr>")[0]
    links = re.findall(r'<a\s[^>]*href="([^"]+)"', head)
    pages = [h for h in links if h.startswith("notebooks/")]
    assert pages == [f"notebooks/{s.stem}.html" for s in sources[:-1]]  # in order, the missing one not linked
    assert sources[-1].name in text_of(index)  # but named, as not built yet
    assert "api/autophoto.html" in links and "api/autophoto/env.html" in links
    want = [docs.site_path(p, tmp_path).relative_to(tmp_path).as_posix() for p in docs.page_sources()]
    assert [h for h in links if h.startswith("docs/")] == want and len(want) >= 10  # every page, in order
    assert readme_opening() in text_of(index)  # the README
    local = [h for h in hrefs(index) if "://" not in h and not h.startswith(("#", "mailto:"))]
    assert not [h for h in local if h.startswith("/") or str(tmp_path) in h or h.endswith(".md")], local
    imgs = re.findall(r'<img[^>]+src="([^"]+)"', index.read_text(encoding="utf-8"))
    assert "docs/capture_initial.jpg" in imgs and (tmp_path / "docs" / "capture_initial.jpg").is_file()


@pytest.fixture(scope="module")
def pages_site(tmp_path_factory):
    """``tools/docs.py --pages-only`` into a fresh folder: the docs pages and the index (a second)."""
    out = _build(tmp_path_factory, "--pages-only", 120)
    assert not (out / "api").exists() and not (out / "notebooks").exists()  # nothing else was built
    return out


def test_pages_only_builds_every_docs_page_offline(docs, pages_site):
    built = sorted(p.relative_to(pages_site).as_posix() for p in (pages_site / "docs").rglob("*.html"))
    want = sorted(docs.site_path(p, pages_site).relative_to(pages_site).as_posix() for p in docs.page_sources())
    assert built == want and "docs/results/table2.html" in built and "docs/reliability.html" in built
    for page in [pages_site / "index.html", *(pages_site / b for b in built)]:
        text = page.read_text(encoding="utf-8")
        assert "<script" not in text and "<link" not in text, page  # nothing to fetch: it reads offline
        ids = {}
        for ref in re.findall(r'(?:href|src)="([^"]+)"', text):
            assert "://" not in ref and not ref.startswith(("/", "file:")), (page, ref)
            path, _, frag = ref.partition("#")
            target = (page.parent / path).resolve() if path else page.resolve()
            if target.parent == (pages_site / "notebooks").resolve():  # the notebooks' pages: a full build's
                assert (ROOT / "docs" / "notebooks" / target.name).is_file(), (page, ref)
                continue
            assert target.is_file() and target.is_relative_to(pages_site.resolve()), (page, ref)
            if frag and target.suffix == ".html":
                if target not in ids:
                    ids[target] = set(re.findall(r'\sid="([^"]+)"', target.read_text(encoding="utf-8")))
                assert frag in ids[target], (page, ref)  # the heading it points at exists


def test_the_command_line_page_holds_every_commands_help(pages_site):
    from autophoto import cli

    text = html.unescape((pages_site / "docs" / "cli.html").read_text(encoding="utf-8"))
    assert "autophoto-docs: cli-help" not in text  # the mark was replaced
    assert len(cli.COMMANDS) > 25
    flat = " ".join(text.split())
    for words in cli.COMMANDS:
        path = "autophoto " + " ".join(words)
        assert f"<code>{path}</code>" in text, path
        assert f"usage: {path} [-h]" in flat, path
        for flag in ("--env.tau-k", "--total-steps") if words == ("train",) else ():
            assert flag in flat  # the config's options are in the reference


TINY = """\
# %% [markdown]
# # 01 · A tiny notebook
#
# An image beside the sources: ![pic](../docs/pic.png)

# %%
import os
print("quick:", os.environ.get("AUTOPHOTO_QUICK"), "in", os.path.basename(os.getcwd()))

# %%
from IPython.display import HTML, display
display(HTML("<b>an HTML output</b>"))
display(HTML('<iframe srcdoc="&lt;p&gt;a viewer held in the page&lt;/p&gt;"></iframe>'))  # render_static()
HTML('<iframe src="http://127.0.0.1:7000/static/"></iframe>')  # jupyter_cell(): a live server

# %%
from autophoto._progress import tqdm
for _ in tqdm(range(3), desc="a progress bar", disable=False):  # as the library's bars: progress=True
    pass
"""


@pytest.mark.slow
def test_a_notebook_page_is_built_kept_while_fresh_and_rebuilt_when_its_inputs_change(docs, tmp_path):
    src = tmp_path / "nb" / "src" / "01_tiny.py"
    src.parent.mkdir(parents=True)
    src.write_text(TINY)
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "pic.png").write_bytes(b"\x89PNG fake")
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "mod.py").write_text("x = 1\n")
    out = tmp_path / "site"
    page, status = docs.build_notebook(src, out, deps=(pkg,))
    assert status == "built" and page == out / "notebooks" / "01_tiny.html"
    text = text_of(page)
    assert "quick: 1 in nb" in text and "an HTML output" in text and "A tiny notebook" in text
    assert "quick mode" in text and docs.page_mode(page) == "quick"
    assert docs.page_source(page) == docs.source_sha256(src)  # the source it was executed from
    assert "The 1 meshcat view(s) below are static snapshots" in text
    assert "1 view(s) below showed a live server" in text
    # no progress bar's states and no tqdm warning about ipywidgets in a page
    assert "a progress bar:" not in text and "IProgress" not in text and "TqdmWarning" not in text
    assert (out / "docs" / "pic.png").read_bytes() == b"\x89PNG fake"  # ../docs/pic.png holds in the site
    assert "../index.html" in hrefs(page)
    built = page.stat().st_mtime_ns

    assert docs.build_notebook(src, out, deps=(pkg,)) == (page, "fresh")
    assert page.stat().st_mtime_ns == built
    for changed in (src, pkg / "mod.py"):  # the source, then a file of the package, changes
        past = time.time() - 10
        os.utime(page, (past, past))
        changed.touch()
        assert docs.build_notebook(src, out, deps=(pkg,))[1] == "built", changed
    assert docs.build_notebook(src, out, deps=(pkg,))[1] == "fresh"
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]


@pytest.mark.slow
def test_a_failing_cell_names_the_notebook_and_cell_and_writes_no_page(docs, tmp_path):
    src = tmp_path / "nb" / "src" / "02_broken.py"
    src.parent.mkdir(parents=True)
    src.write_text("# %% [markdown]\n# # 02 · Broken\n\n# %%\nx = 1\n\n# %%\nraise ValueError('no view here')\n")
    out = tmp_path / "site"
    page = docs.page_of(src, out)
    page.parent.mkdir(parents=True)
    page.write_text("the previous page")
    past = time.time() - 10
    os.utime(page, (past, past))  # older than its source: rebuilt
    with pytest.raises(docs.NotebookError) as e:
        docs.build_notebook(src, out, deps=())
    msg = str(e.value)
    assert "notebook 02_broken: cell 3 of 3" in msg and f"{src}, line 8" in msg, msg
    assert "ValueError: no view here" in msg, msg
    assert [p for p in out.rglob("*") if p.is_file()] == [page]  # no partial page, no temporary
    assert page.read_text() == "the previous page"


def test_a_page_of_another_mode_is_not_fresh_unless_it_is_a_full_one(docs, tmp_path):
    src, page = tmp_path / "01_x.py", tmp_path / "site" / "notebooks" / "01_x.html"
    src.write_text("# %%\n")
    page.parent.mkdir(parents=True)
    for built, wanted, fresh in (("quick", "quick", True), ("quick", "full", False), ("full", "quick", True),
                                 ("full", "full", True), (None, "quick", False)):
        page.write_text("<html></html>" + (f"\n<!-- autophoto-docs mode={built} -->\n" if built else ""))
        assert docs.is_fresh(src, page, wanted, deps=()) is fresh, (built, wanted)
    page.write_text("<html></html>\n<!-- autophoto-docs mode=full -->\n")
    past = time.time() - 10
    os.utime(page, (past, past))
    assert not docs.is_fresh(src, page, "full", deps=())  # older than its source


def test_only_names_a_notebook_that_exists(docs, capsys):
    with pytest.raises(SystemExit) as e:
        docs.main(["--only", "99_nothing", "--out", "unused"])
    assert e.value.code == 2 and "01_aesthetics" in capsys.readouterr().err


def _fake_full_page(site: Path, bundle: str) -> Path:
    """A site page as a full build writes it: two meshcat snapshots (each the viewer's code and its
    scene's data), a local image and the link back to the index."""
    viewer = f"<html><body><script>{bundle}</script><script>var viewer = new MeshCat.Viewer(); load('scene')</script>"
    frame = '<iframe srcdoc="' + html.escape(viewer, quote=True) + '"></iframe>'
    page = site / "notebooks" / "05_x.html"
    page.parent.mkdir(parents=True)
    page.write_text(f'<a href="../index.html">back</a><img src="../docs/pic.png">{frame}<p>and</p>{frame}'
                    f"\n<!-- autophoto-docs mode=full source={'a' * 64} -->\n")
    return page


def test_a_full_page_is_published_with_one_shared_viewer_and_the_repos_images(docs, tmp_path):
    bundle = "/*webpack*/ window.MeshCat = {};" + "x" * 120_000
    site, repo = tmp_path / "site", tmp_path / "repo"
    page = _fake_full_page(site, bundle)
    (repo / "docs").mkdir(parents=True)
    (repo / "docs" / "pic.png").write_bytes(b"\x89PNG")
    dest = repo / "docs" / "notebooks"
    stale = dest / "_static" / "meshcat-000000000000.js"  # a viewer no page uses any more
    stale.parent.mkdir(parents=True)
    stale.write_text("old")
    pub = docs.publish_page(page, site, dest, repo=repo)
    text = pub.read_text()
    shared = list((dest / "_static").glob("meshcat-*.js"))
    assert len(shared) == 1 and shared[0].read_text() == bundle and not stale.exists()
    assert text.count(f"_static/{shared[0].name}") == 2 and "x" * 1000 not in text
    assert text.count("new MeshCat.Viewer()") == 2  # each scene's own data stays in its page
    assert 'src="../pic.png"' in text and 'href="../../README.md"' in text  # the repo's image and README
    assert docs.page_mode(pub) == "full" and docs.page_source(pub) == "a" * 64
    page.write_text(page.read_text().replace("mode=full", "mode=quick"))
    with pytest.raises(ValueError, match="only full-mode pages are published"):
        docs.publish_page(page, site, dest, repo=repo)


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH: `apt-get install chromium` (make test installs "
                                             "it where apt is available) to open a published page in a browser")
def test_a_published_meshcat_snapshot_loads_its_shared_viewer_in_a_browser(docs, tmp_path):
    import numpy as np
    from conftest import screenshot

    from autophoto.viz import meshcat_viz as mv
    from autophoto.viz.scene3d import show_episode
    from autophoto.world.navigation import Navigator
    from autophoto.world.scenes import make_scene

    scene = make_scene("apartments", 1000)
    nav = Navigator(scene)
    start = nav.sample_pose(np.random.default_rng(0))
    poses = [start, nav.move(start, 1)[0], nav.move(nav.move(start, 1)[0], 1)[0]]
    views = [np.full((16, 16, 3), 128, np.uint8)] * len(poses)
    with mv.open_visualizer() as session:
        show_episode(session.vis, scene, poses, views)
        snapshot = session.vis.render_static(height=600)
    frame = snapshot if isinstance(snapshot, str) else snapshot.data
    site = tmp_path / "site"
    page = site / "notebooks" / "02_x.html"
    page.parent.mkdir(parents=True)
    page.write_text(f'<html><body style="margin:0">{frame}</body></html>\n<!-- autophoto-docs mode=full -->\n')
    pub = docs.publish_page(page, site, tmp_path / "pub")
    assert "_static/meshcat-" in pub.read_text() and pub.stat().st_size < page.stat().st_size - 500_000
    img = screenshot(pub, tmp_path / "shot.png").astype(int)
    assert img.std(axis=(0, 1)).min() > 20, "the published snapshot shows one flat colour: its viewer did not load"


def test_tqdm_disable_turns_off_the_bars_a_caller_asked_for(monkeypatch, capsys):
    """The docs build runs its kernels with TQDM_DISABLE=1; the library's bars pass
    ``disable=not progress``, which tqdm's own environment default would lose to."""
    from autophoto._progress import tqdm

    monkeypatch.setenv("TQDM_DISABLE", "1")
    assert tqdm(range(3), disable=False).disable
    monkeypatch.delenv("TQDM_DISABLE")
    bar = tqdm(range(3), disable=False)
    assert not bar.disable
    bar.close()
