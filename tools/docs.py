"""`make docs`: the documentation site, built offline.

Usage: python tools/docs.py [--out DIR] [--quick] [--only NAME ... | --api-only | --pages-only] [--force]
[--timeout S]

Writes into DIR (default docs/_build/site, ignored by git)::

    index.html              the README, after links to every page below (relative links only)
    docs/NAME.html ...      each documentation page, docs/**/*.md (the results, the two worlds, the
                            library guide, the command line, reliability and safety, building), at its
                            path in the repo; docs/cli.md takes the generated ``--help`` of every
                            command. Rendered with mistune into plain HTML, the style inline, no
                            script and nothing fetched from the network; links between pages, to the
                            README and to the notebooks' pages are made relative within the site
    api/                    the API reference of the autophoto package (pdoc): its public modules
                            (no ``_x`` module), each with its public names
    notebooks/NAME.html     each notebook of notebooks/src/NAME.py, built as `make notebooks` does
                            and executed (nbconvert) in notebooks/ with its real budgets against the
                            shipped artifacts, or with AUTOPHOTO_QUICK=1 (--quick)
    docs/...                the README's, the pages' and the notebooks' local images, at their paths
                            in the repo

--pages-only builds the documentation pages and the index alone (a second or two: nothing is
executed), the check to run after editing a page.

and publishes every full-mode page into docs/notebooks/NAME.html, which git keeps, so that the
notebooks can be read with their outputs without running anything (the README's notebook table
links them): there each meshcat snapshot's viewer code (~0.85 MB) is one shared file,
``docs/notebooks/_static/meshcat-<sha>.js``, the local images point at the repo's own files, and
the page records the SHA-256 of the source it was executed from (a test checks that every
published page is its notebook's current source, run in full mode).

The API reference is rebuilt when a file of the package (or this tool) is newer than it; a
notebook is executed again only when its page is older than its source or any file of the
package, or was made in another mode (a fresh --full page is kept by a quick build; --force
rebuilds). Every page is written to a temporary file and renamed into place, so a failing
notebook leaves its previous page (or none), never a partial one; the build goes on with the
others and exits 1, naming the notebook, the cell and the line of its source.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import os
import re
import shutil
import sys
import time
import warnings
from pathlib import Path

from autophoto._io import atomic_write, make_temp_dir, swap_in

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "autophoto"
SOURCES = ROOT / "notebooks" / "src"
DEFAULT_OUT = ROOT / "docs" / "_build" / "site"
TEMPLATES = Path(__file__).resolve().parent / "pdoc"
PUBLISHED = ROOT / "docs" / "notebooks"
MARK = re.compile(rb"<!-- autophoto-docs mode=(\w+)(?: source=([0-9a-f]{64}))? -->\s*$")
# the viewer's own code inside a meshcat snapshot (render_static): a webpack bundle of ~0.85 MB
MESHCAT_BUNDLE = re.compile(r"<script>((?:(?!</script>).){100000,})</script>", re.S)
SRCDOC = re.compile(r'(<iframe\s[^>]*?srcdoc=")([^"]*)(")', re.I | re.S)
IMG_SRC = re.compile(r'(<img\s[^>]*?src=")([^"]+)(")', re.I)
IMAGE = re.compile(r"!\[[^\]]*\]\(([^)\s]+)")
# reST that pdoc leaves as is: ``:class:`~a.b.C``` (pdoc links ``a.b.C``, not ``~a.b.C``) and the
# ``::`` that ends a paragraph before a literal block (reST shows ``:``)
# a meshcat view in a cell's output: a snapshot held in the page (``vis.render_static()``), or an
# iframe onto the live server of the kernel that ran it (``vis.jupyter_cell()``), gone in a saved page
STATIC_VIEW = re.compile(r"<iframe\s+srcdoc=", re.I)
LIVE_VIEW = re.compile(r"<iframe[^>]*\ssrc=[\"']https?://(127\.0\.0\.1|localhost|0\.0\.0\.0)", re.I)
RST_TILDE = re.compile(r"(:[a-z]+:`)~")
RST_LITERAL = re.compile(r"(?<=\S)::[ \t]*$(?=\n[ \t]*\n)", re.M)


class NotebookError(RuntimeError):
    """A notebook cell failed: the message names the notebook, the cell and its source line."""


# ---- the API reference -------------------------------------------------------------------------

def public_modules(package: Path = PACKAGE) -> list[str]:
    """Every module of ``package`` whose dotted name has no part starting with ``_`` (packages by
    their ``__init__``), sorted, the package first."""
    names = []
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        if "__pycache__" in path.parts or any(p.startswith("_") for p in parts):
            continue
        names.append(".".join(parts))
    return sorted(names, key=lambda n: (n.count(".") > 0, n))


def build_api(out: Path, modules: list[str] | None = None, force: bool = True) -> tuple[Path, str]:
    """The pdoc reference of ``modules`` (default: :func:`public_modules`) into ``out/api``
    (replaced whole), ``(folder, "built" | "fresh")``; without ``force`` kept while newer than
    every file of the package and of this tool. Fails on any warning pdoc gives (a module that
    does not import, a docstring it cannot convert)."""
    root = out / "api" / "autophoto.html"
    if not force and root.exists() and root.stat().st_mtime > newest_mtime([PACKAGE, __file__, TEMPLATES]):
        return out / "api", "fresh"
    import jinja2
    import pdoc
    import pdoc.render

    modules = modules or public_modules()
    pdoc.render.configure(docformat="restructuredtext", template_directory=TEMPLATES,
                          footer_text=f"AutoPhoto {_version()}")

    def public_submodules(name: str) -> list[str]:
        return [m for m in modules if m.rpartition(".")[0] == name]

    pdoc.render.env.globals["public_submodules"] = public_submodules
    to_markdown = pdoc.render.env.filters["to_markdown"]
    to_markdown = getattr(to_markdown, "__wrapped__", to_markdown)

    @jinja2.pass_context
    def rst_to_markdown(context, docstring: str) -> str:
        return to_markdown(context, RST_LITERAL.sub(":", RST_TILDE.sub(r"\1", docstring)))

    rst_to_markdown.__wrapped__ = to_markdown
    pdoc.render.env.filters["to_markdown"] = rst_to_markdown
    out.mkdir(parents=True, exist_ok=True)
    tmp = make_temp_dir(out, "building", "api", "API reference")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            pdoc.pdoc(*modules, output_directory=tmp)
        ours = [w for w in caught if "pdoc" in Path(w.filename).parts]
        if ours:
            raise RuntimeError("pdoc: " + "\n".join(str(w.message) for w in ours))
        swap_in(tmp, out / "api")  # the old reference (marked when it was built) or the new one, never half
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out / "api", "built"


# ---- the notebooks -----------------------------------------------------------------------------

def notebook_sources(src_dir: Path = SOURCES) -> list[Path]:
    """The notebooks' percent-format sources, in their order (01_..., 02_...)."""
    return sorted(src_dir.glob("*.py"))


def page_of(src: Path, out: Path) -> Path:
    return out / "notebooks" / f"{src.stem}.html"


def title_of(src: Path) -> str:
    """The first markdown heading of a notebook source (``# # 02 · MuJoCo scenes...``)."""
    for line in src.read_text(encoding="utf-8").splitlines():
        if line.startswith("# #"):
            return line.lstrip("# ").strip()
    return src.stem


def _mark(page: Path):
    try:
        with open(page, "rb") as f:
            f.seek(max(0, page.stat().st_size - 300))
            return MARK.search(f.read())
    except OSError:
        return None


def page_mode(page: Path) -> str | None:
    """The mode (quick / full) a page was built in, None if it is not one of ours."""
    m = _mark(page)
    return m.group(1).decode() if m else None


def page_source(page: Path) -> str | None:
    """The SHA-256 of the notebook source a page was executed from (None: not recorded)."""
    m = _mark(page)
    return m.group(2).decode() if m and m.group(2) else None


def source_sha256(src: Path) -> str:
    import hashlib

    return hashlib.sha256(src.read_bytes()).hexdigest()


def newest_mtime(paths) -> float:
    """The newest modification time of the files in ``paths`` (folders: every file in them)."""
    newest = 0.0
    for p in map(Path, paths):
        files = (f for f in p.rglob("*") if f.is_file() and "__pycache__" not in f.parts) if p.is_dir() else [p]
        for f in files:
            newest = max(newest, f.stat().st_mtime)
    return newest


def is_fresh(src: Path, page: Path, mode: str, deps=(PACKAGE,)) -> bool:
    """The page exists, is newer than ``src`` and every file of ``deps``, and was built in
    ``mode`` (or in full mode: a full page is kept by a quick build)."""
    built = page_mode(page)
    if built is None or (built != mode and built != "full"):
        return False
    return page.stat().st_mtime > newest_mtime([src, *deps])


@contextlib.contextmanager
def _quick_env(full: bool):
    """The environment of the kernels started inside: AUTOPHOTO_QUICK=1 (unset with ``full``),
    and TQDM_DISABLE=1, since a page is read after the run and its progress bars would be
    hundreds of lines of a bar's states."""
    want = {"AUTOPHOTO_QUICK": None if full else "1", "TQDM_DISABLE": "1"}
    old = {k: os.environ.get(k) for k in want}
    for k, v in want.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _cell_line(src: Path, index: int) -> int:
    """The line of ``src`` where cell ``index``'s text starts (after its ``# %%`` marker), 1-based."""
    markers = [i + 2 for i, line in enumerate(src.read_text(encoding="utf-8").splitlines())
               if line.startswith("# %%")]
    return markers[index] if index < len(markers) else 0


def _strip_ansi(text: str) -> str:
    return re.sub(r"\x1b\[[0-9;]*m", "", text)


def _count_outputs(nb, pattern: re.Pattern) -> int:
    """How many cell outputs of ``nb`` hold HTML that matches ``pattern``."""
    n = 0
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            html = o.get("data", {}).get("text/html", "")
            n += bool(pattern.search("".join(html) if isinstance(html, list) else html))
    return n


def _banner(src: Path, mode: str, seconds: float, nb) -> str:
    how = ("in quick mode (`AUTOPHOTO_QUICK=1`: small budgets, as `make test` runs it)" if mode == "quick"
           else "with its real budgets, against the shipped artifacts (`make docs`)")
    text = (f"*This page: `notebooks/src/{src.name}` executed {how}, "
            f"{datetime.date.today().isoformat()}, in {seconds:.0f} s. [Back to the index](../index.html).*")
    static = _count_outputs(nb, STATIC_VIEW)
    if static:
        text += (f"\n\n*The {static} meshcat view(s) below are static snapshots embedded in the page "
                 "(`render_static`): they need no server; drag to orbit, and press play in the "
                 "viewer's Animations panel to replay a path.*")
    live = _count_outputs(nb, LIVE_VIEW)
    if live:
        text += (f"\n\n**{live} view(s) below showed a live server of the run that made this page "
                 "(an iframe onto localhost); that server is gone, so they stay empty here. Run the "
                 "notebook (`make lab`) to see them.**")
    return text


def build_notebook(src: Path, out: Path, *, full: bool = False, timeout: int = 1800, force: bool = False,
                   deps=(PACKAGE,)) -> tuple[Path, str]:
    """Execute the notebook of ``src`` (run in ``src``'s notebooks folder, as nbmake and
    `make lab` do) and write its HTML page; ``(page, "built" | "fresh")``. Raises
    :class:`NotebookError` for a failing cell, writing nothing."""
    import jupytext
    import nbformat
    from nbconvert import HTMLExporter
    from nbconvert.preprocessors import CellExecutionError, ExecutePreprocessor

    mode = "full" if full else "quick"
    page = page_of(src, out)
    if not force and is_fresh(src, page, mode, deps):
        return page, "fresh"
    nb = jupytext.read(src)  # the cells `make notebooks` builds (percent format)
    workdir = src.parent.parent
    t0 = time.monotonic()
    running = [None]  # the index of the cell being executed

    def on_cell_execute(cell, cell_index):
        running[0] = cell_index

    with _quick_env(full):
        try:
            ExecutePreprocessor(timeout=timeout, kernel_name="python3", on_cell_execute=on_cell_execute).preprocess(
                nb, {"metadata": {"path": str(workdir)}})
        except Exception as e:  # a cell's error, a cell's timeout, a dead kernel
            index = running[0]
            where = (f"cell {index + 1} of {len(nb.cells)} ({src}, line {_cell_line(src, index)})"
                     if index is not None else f"{src}, before its first cell")
            what = (f"raised {e.ename}: {e.evalue}\n{_strip_ansi(e.traceback)[-3000:]}"
                    if isinstance(e, CellExecutionError) else f"failed: {type(e).__name__}: {e}")
            raise NotebookError(f"notebook {src.stem}: {where} {what}") from None
    seconds = time.monotonic() - t0
    nb.cells.insert(0, nbformat.v4.new_markdown_cell(_banner(src, mode, seconds, nb)))
    nb.metadata["title"] = title_of(src)
    html, _ = HTMLExporter(template_name="lab").from_notebook_node(
        nb, resources={"metadata": {"name": src.stem, "path": str(workdir)}})
    markdown = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    _copy_images(markdown, workdir, page.parent, out)
    copy_mathjax(page.parent / "_static")
    html = local_mathjax(html)  # the formulas typeset offline
    _write_atomic(page, html + f"\n<!-- autophoto-docs mode={mode} source={source_sha256(src)} -->\n")
    return page, "built"


# ---- the published pages -------------------------------------------------------------------------

def publish_page(page: Path, out: Path, dest: Path = PUBLISHED, repo: Path = ROOT) -> Path:
    """Copy the site's full-mode ``page`` into ``dest`` (docs/notebooks/, kept in git): each
    meshcat snapshot's viewer code moved into one shared ``dest/_static/meshcat-<sha>.js`` (a
    snapshot's ``srcdoc`` document resolves it against the page's own address), the local images
    re-pointed from the site's copies to the repo's files (``repo``), the link back to the index
    pointed at the README. Refuses a quick-mode page: what is published is the real result."""
    import hashlib
    import html as _html

    if page_mode(page) != "full":
        raise ValueError(f"{page}: built in {page_mode(page) or 'no known'} mode; only full-mode pages are "
                         "published (make docs, without DOCS_QUICK=1)")
    text = page.read_text(encoding="utf-8")
    static = dest / "_static"

    def shared(m: re.Match) -> str:
        doc = _html.unescape(m.group(2))

        def to_file(b: re.Match) -> str:
            code = b.group(1)
            if "webpack" not in code or "MeshCat" not in code:  # the viewer's code, not the scene's data
                return b.group(0)
            name = f"meshcat-{hashlib.sha256(code.encode()).hexdigest()[:12]}.js"
            if not (static / name).is_file():
                _write_atomic(static / name, code)
            return f'<script src="_static/{name}"></script>'

        return m.group(1) + _html.escape(MESHCAT_BUNDLE.sub(to_file, doc), quote=True) + m.group(3)

    def image(m: re.Match) -> str:
        href = m.group(2)
        if "://" in href or href.startswith(("data:", "/", "#")):
            return m.group(0)
        in_site = (page.parent / href).resolve()
        if not in_site.is_relative_to(out.resolve()):
            return m.group(0)
        target = repo / in_site.relative_to(out.resolve())
        return m.group(1) + os.path.relpath(target, dest) + m.group(3) if target.is_file() else m.group(0)

    text = local_mathjax(IMG_SRC.sub(image, SRCDOC.sub(shared, text)))
    copy_mathjax(static)
    text = text.replace('href="../index.html"', f'href="{os.path.relpath(repo / "README.md", dest)}"')
    _write_atomic(dest / page.name, text)
    prune_static(dest)
    return dest / page.name


# MathJax's CDN script and its configuration in a page nbconvert wrote, and the local copy the
# pages load instead (docs/notebooks/_static/mathjax: MathJax 3, see VENDORED.txt there)
NBCONVERT_MATHJAX = re.compile(r"<!-- Load mathjax -->.*?<!-- End of mathjax configuration -->", re.S)
MATHJAX_DIR = PUBLISHED / "_static" / "mathjax"
MATHJAX_SCRIPT = "tex-chtml-full.js"
LOCAL_MATHJAX = """<!-- Load mathjax: the local copy, so that the formulas typeset offline -->
<script>
window.MathJax = {{
  tex: {{inlineMath: [['$', '$'], ['\\(', '\\)']], displayMath: [['$$', '$$'], ['\\[', '\\]']],
        processEscapes: true, processEnvironments: true, tags: 'ams'}},
  options: {{enableMenu: false}},
  chtml: {{displayAlign: 'center'}}
}};
</script>
<script src="{src}" id="MathJax-script" async></script>
<!-- End of mathjax configuration -->"""


def local_mathjax(text: str, static: str = "_static") -> str:
    """``text`` (a page nbconvert wrote) loading MathJax from ``static``/mathjax (relative to the
    page) instead of a CDN, with the same delimiters; idempotent. A page without MathJax is
    returned as it is."""
    block = LOCAL_MATHJAX.format(src=f"{static}/mathjax/{MATHJAX_SCRIPT}")
    return NBCONVERT_MATHJAX.sub(lambda m: block, text)


def copy_mathjax(static_dir: Path) -> Path:
    """The local MathJax copied into ``static_dir``/mathjax (the site's copy of the vendored one)."""
    dest = static_dir / "mathjax"
    if dest.resolve() != MATHJAX_DIR.resolve():
        shutil.copytree(MATHJAX_DIR, dest, dirs_exist_ok=True)
    return dest


def prune_static(dest: Path = PUBLISHED) -> list[Path]:
    """Remove the shared files of ``dest/_static`` that no published page uses any more (a
    viewer of an older meshcat); returns them."""
    used = set()
    for page in dest.glob("*.html"):
        used.update(re.findall(r"_static/(meshcat-[0-9a-f]{12}\.js)", page.read_text(encoding="utf-8")))
    gone = [f for f in (dest / "_static").glob("meshcat-*.js") if f.name not in used]
    for f in gone:
        f.unlink()
    return gone


# ---- the documentation pages (docs/**/*.md) ----------------------------------------------------

#: the pages' order in the index (a page not named here comes after, by path); each is a markdown
#: file under docs/, built to the same path in the site with .html
PAGE_ORDER = ("docs/results/table2.md", "docs/results/table1.md", "docs/results/table3.md",
              "docs/results/loss-ablation.md", "docs/results/study.md", "docs/results/training.md",
              "docs/results/benchmarks.md", "docs/results/scenes.md", "docs/results/reproduce.md",
              "docs/worlds.md", "docs/guide.md", "docs/ablation-grid.md", "docs/cli.md", "docs/cluster.md",
              "docs/reliability.md", "docs/building.md")
#: where docs/cli.md takes the generated reference of every command (`autophoto ... --help`)
CLI_HELP_MARK = "<!-- autophoto-docs: cli-help -->"
CLI_HELP_COLUMNS = 100
LINK = re.compile(r"\]\(([^)\s]+)")
PAGE_CSS = """
body { font: 15px/1.5 system-ui, -apple-system, "Segoe UI", sans-serif; color: #1b1b1b; margin: 0; }
main { max-width: 72rem; margin: 0 auto; padding: 1rem 1.5rem 4rem; }
nav { font-size: 13px; padding: .6rem 1.5rem; background: #f3f4f6; border-bottom: 1px solid #ddd; }
h1, h2, h3 { line-height: 1.25; } h2 { border-bottom: 1px solid #e5e5e5; padding-bottom: .2rem; }
code { font: 13px/1.4 ui-monospace, "SFMono-Regular", Menlo, monospace; background: #f3f4f6;
       padding: .05rem .25rem; border-radius: 3px; }
pre { background: #f6f8fa; padding: .7rem 1rem; overflow-x: auto; border-radius: 4px; }
pre code { background: none; padding: 0; }
table { border-collapse: collapse; margin: .8rem 0; display: block; overflow-x: auto; }
th, td { border: 1px solid #d0d7de; padding: .25rem .55rem; vertical-align: top; }
th { background: #f6f8fa; } img { max-width: 100%; }
"""


def page_sources(docs_dir: Path = ROOT / "docs") -> list[Path]:
    """The documentation pages: every markdown file under ``docs_dir`` (not the built site), in
    :data:`PAGE_ORDER`, then the others by path."""
    found = [p for p in docs_dir.rglob("*.md") if "_build" not in p.relative_to(docs_dir).parts]
    order = {name: i for i, name in enumerate(PAGE_ORDER)}

    def key(p: Path):
        rel = p.relative_to(docs_dir.parent).as_posix()
        return (order.get(rel, len(order)), rel)

    return sorted(found, key=key)


def page_title(src: Path) -> str:
    """A page's first ``# `` heading (the file's name when it has none)."""
    for line in src.read_text(encoding="utf-8").splitlines():
        if line.startswith("# "):
            return line[2:].strip()
    return src.stem


def site_path(src: Path, out: Path, repo: Path = ROOT) -> Path:
    """Where a page of ``repo`` is in the site: the README is ``index.html``, a markdown page its
    own path with ``.html``."""
    if src.resolve() == (repo / "README.md").resolve():
        return out / "index.html"
    return (out / src.resolve().relative_to(repo.resolve())).with_suffix(".html")


def cli_help_markdown(columns: int = CLI_HELP_COLUMNS) -> str:
    """The reference of the command line: ``autophoto --help`` and the help of every command, each
    under its own heading, as it prints them at ``columns`` characters. An alias (``demo`` for
    ``capture``) is named beside its command."""
    from autophoto import cli

    parts = [f"### `autophoto`\n\n```text\n{cli.help_text((), columns).rstrip()}\n```\n"]
    for words in cli.COMMANDS:
        alias = [a for a, w in cli.ALIASES.items() if (w,) == words]
        also = f" (also: {', '.join(f'`autophoto {a}`' for a in alias)})" if alias else ""
        parts.append(f"### `autophoto {' '.join(words)}`{also}\n\n```text\n{cli.help_text(words, columns).rstrip()}"
                     "\n```\n")
    return "\n".join(parts)


def _slug(text: str, used: set) -> str:
    """A heading's id as GitHub makes it (lower case, punctuation dropped, spaces to hyphens), so
    that a link to ``page.md#heading`` holds both there and in the site; unique within ``used``."""
    base = re.sub(r"[^\w\- ]", "", html_text(text).strip().lower()).replace(" ", "-") or "section"
    slug, n = base, 1
    while slug in used:
        n += 1
        slug = f"{base}-{n}"
    used.add(slug)
    return slug


def html_text(fragment: str) -> str:
    import html as _html

    return _html.unescape(re.sub(r"<[^>]+>", "", fragment))


def site_href(href: str, src: Path, page: Path, out: Path, repo: Path = ROOT) -> str:
    """``href``, written in the repo's file ``src``, as a link from the site's ``page``: the README
    is the index, a markdown page its ``.html``, a published notebook page (docs/notebooks/) the
    site's own page of that notebook, a local file (an image) its copy in the site at its repo
    path (copied here). Other addresses are kept."""
    if "://" in href or href.startswith(("#", "mailto:", "data:", "/")):
        return href
    path, _, frag = href.partition("#")
    target = (src.parent / path).resolve()
    if not target.is_relative_to(repo.resolve()):
        return href
    rel = target.relative_to(repo.resolve())
    if target == (repo / "README.md").resolve() or target.suffix == ".md":
        dest = site_path(target, out, repo)
    elif rel.parts[:2] == ("docs", "notebooks") and target.suffix == ".html":
        dest = out / "notebooks" / target.name
    elif target.is_file():
        dest = out / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        if not dest.exists() or dest.stat().st_mtime < target.stat().st_mtime:
            shutil.copy2(target, dest)
    else:
        return href
    return os.path.relpath(dest, page.parent) + (f"#{frag}" if frag else "")


def render_body(text: str, src: Path, page: Path, out: Path, repo: Path = ROOT, used: set | None = None) -> str:
    """The markdown ``text`` (written as the file ``src`` of ``repo``) as HTML for the site's
    ``page``: tables, code blocks, headings with ids (unique within ``used``), every link made
    relative within the site (:func:`site_href`)."""
    import mistune

    used = set() if used is None else used

    class Renderer(mistune.HTMLRenderer):
        def heading(self, text, level, **attrs):
            return f'<h{level} id="{_slug(text, used)}">{text}</h{level}>\n'

        def link(self, text, url, title=None):
            return super().link(text, site_href(url, src, page, out, repo), title)

        def image(self, text, url, title=None):
            return super().image(text, site_href(url, src, page, out, repo), title)

    md = mistune.create_markdown(renderer=Renderer(escape=False), plugins=["table", "strikethrough"])
    return md(text)


def render_page(text: str, src: Path, page: Path, out: Path, title: str, repo: Path = ROOT) -> str:
    """The markdown ``text`` (the file ``src`` of ``repo``) as a standalone HTML page at
    ``page`` of the site ``out`` (:func:`render_body`), its style inline: nothing is fetched
    from the network, so the page reads the same offline."""
    body = render_body(text, src, page, out, repo)
    index = os.path.relpath(out / "index.html", page.parent)
    nav = (f'<nav><a href="{index}">AutoPhoto documentation</a> · autophoto {_version()} · built by '
           f"<code>make docs</code> from <code>{src.resolve().relative_to(repo.resolve()).as_posix()}</code></nav>")
    return html_page(title, nav, body)


def html_page(title: str, nav: str, body: str) -> str:
    """A standalone page: ``nav`` above ``body``, the style inline, no script."""
    import html as _html

    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{_html.escape(title)}</title>\n<style>{PAGE_CSS}</style>\n</head>\n<body>\n{nav}\n"
            f"<main>\n{body}</main>\n</body>\n</html>\n")


def page_markdown(src: Path) -> str:
    """A page's markdown as the site shows it: docs/cli.md with the generated reference of every
    command in place of :data:`CLI_HELP_MARK`."""
    text = src.read_text(encoding="utf-8")
    if CLI_HELP_MARK in text:
        text = text.replace(CLI_HELP_MARK, cli_help_markdown())
    return text


def build_pages(out: Path, sources: list[Path] | None = None, repo: Path = ROOT) -> list[Path]:
    """Every documentation page (:func:`page_sources`) as HTML in the site, at its repo path;
    returns the pages written. Each is rebuilt every time (they take well under a second)."""
    written = []
    for src in page_sources() if sources is None else sources:
        page = site_path(src, out, repo)
        _write_atomic(page, render_page(page_markdown(src), src, page, out, page_title(src), repo))
        written.append(page)
    return written


# ---- the index ---------------------------------------------------------------------------------

def build_index(out: Path, sources: list[Path] | None = None, readme: Path = ROOT / "README.md",
                pages: list[Path] | None = None) -> Path:
    """``out/index.html``: links to each notebook's page that exists (in the order of
    ``sources``), to every documentation page (:func:`page_sources`) and to the API reference,
    then the README; rendered like the pages (:func:`render_body`: relative links, the style
    inline, no script)."""
    sources = notebook_sources() if sources is None else sources
    pages = page_sources() if pages is None else pages
    repo = readme.parent
    index = out / "index.html"
    lines = [f"# AutoPhoto documentation\n\nBuilt by `make docs` on {datetime.date.today().isoformat()} "
             f"(autophoto {_version()}); every link is relative and nothing is fetched from the network, so "
             "this folder can be opened from disk or served (`python -m http.server --bind 127.0.0.1`). "
             "The notebooks' pages typeset their formulas with MathJax, which the browser fetches when it is "
             "online; offline they show as TeX.\n",
             "## The notebooks, executed\n"]
    for i, src in enumerate(sources, 1):
        page = page_of(src, out)
        if page.exists():
            mode = page_mode(page) or "?"
            lines.append(f"{i}. [{title_of(src)}](docs/notebooks/{page.name}) (executed, {mode} mode)")
        else:
            lines.append(f"{i}. {title_of(src)} (`notebooks/src/{src.name}`: not built yet, `make docs`)")
    lines.append("\n## Documentation pages\n")
    for src in pages:
        rel = os.path.relpath(src.resolve(), repo.resolve())
        lines.append(f"- [{page_title(src)}]({Path(rel).as_posix()})")
    lines.append("\n## API reference\n")
    api = out / "api"
    if (api / "autophoto.html").exists():
        subs = sorted(p.stem for p in (api / "autophoto").glob("*.html"))
        lines.append("[`autophoto`](api/autophoto.html): the package and its public modules, "
                     + ", ".join(f"[{s}](api/autophoto/{s}.html)" for s in subs) + ".")
    else:
        lines.append("Not built yet (`make docs`).")
    used: set = set()
    head = render_body("\n".join(lines), readme, index, out, repo, used)
    body = render_body(readme.read_text(encoding="utf-8"), readme, index, out, repo, used)
    nav = f"<nav>AutoPhoto documentation · autophoto {_version()}</nav>"
    _write_atomic(index, html_page("AutoPhoto documentation",
                                   nav, f'<section id="contents">\n{head}</section>\n<hr>\n{body}'))
    return index


# ---- helpers -----------------------------------------------------------------------------------

def _version() -> str:
    text = (PACKAGE / "__init__.py").read_text(encoding="utf-8")
    m = re.search(r'__version__ = "([^"]+)"', text)
    return m.group(1) if m else "?"


def _copy_images(markdown: str, src_dir: Path, page_dir: Path, out: Path) -> None:
    """Copy the local images ``markdown`` (written in ``src_dir``) shows to the same place
    relative to ``page_dir``, so that its relative links hold in the site."""
    for href in IMAGE.findall(markdown):
        if "://" in href or href.startswith(("data:", "/", "#")):
            continue
        source = (src_dir / href).resolve()
        target = (page_dir / href).resolve()
        if source.is_file() and target.is_relative_to(out.resolve()):
            target.parent.mkdir(parents=True, exist_ok=True)
            if not target.exists() or target.stat().st_mtime < source.stat().st_mtime:
                shutil.copy2(source, target)


def _write_atomic(path: Path, text: str) -> None:
    data = text.encode("utf-8")
    atomic_write(path, lambda f: f.write(data))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the site's folder (default %(default)s)")
    p.add_argument("--quick", action="store_true",
                   help="execute the notebooks with AUTOPHOTO_QUICK=1 (small budgets; nothing is published)")
    p.add_argument("--full", action="store_true", help="(the default) the notebooks' real budgets")
    p.add_argument("--publish", type=Path, default=PUBLISHED,
                   help="where full-mode pages are published (default %(default)s; kept in git)")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--only", metavar="NAME", action="append",
                   help="only this notebook (its name or number, e.g. 02; repeatable), and the index")
    which.add_argument("--api-only", action="store_true", help="only the API reference (and the pages and the index)")
    which.add_argument("--pages-only", action="store_true",
                       help="only the documentation pages of docs/ and the index (no API, no notebook; seconds)")
    p.add_argument("--force", action="store_true", help="rebuild pages even when they are fresh")
    p.add_argument("--timeout", type=int, default=1800, help="seconds a cell may run (default %(default)s)")
    a = p.parse_args(argv)
    if a.quick and a.full:
        p.error("--quick and --full: choose one (full is the default)")
    a.full = not a.quick
    out = a.out.resolve()
    sources = notebook_sources()
    todo = [] if a.api_only or a.pages_only else sources
    if a.only:
        unknown = [n for n in a.only if not any(n in (s.stem, s.stem.split("_")[0]) for s in sources)]
        if unknown:
            p.error(f"--only {unknown[0]}: no such notebook; there are {', '.join(s.stem for s in sources)}")
        todo = [s for s in sources if s.stem in a.only or s.stem.split("_")[0] in a.only]
    failed = []
    if not a.only and not a.pages_only:
        t0 = time.monotonic()
        print("api: pdoc autophoto ...", flush=True)
        try:
            api, status = build_api(out, force=a.force)
        except Exception as e:  # an import error, a docstring pdoc cannot convert
            print(f"api: FAILED {type(e).__name__}: {e}", file=sys.stderr, flush=True)
            return 1
        print(f"api: {sum(1 for _ in api.rglob('*.html'))} pages "
              + (f"built in {time.monotonic() - t0:.0f} s" if status == "built" else "fresh, kept")
              + f" -> {os.path.relpath(api)}", flush=True)
    for i, src in enumerate(todo, 1):
        t0 = time.monotonic()
        print(f"[{i}/{len(todo)}] {src.stem} ({'full' if a.full else 'quick'}) ...", flush=True)
        try:
            page, status = build_notebook(src, out, full=a.full, timeout=a.timeout, force=a.force)
        except NotebookError as e:
            failed.append(src.stem)
            print(f"[{i}/{len(todo)}] FAILED {e}", file=sys.stderr, flush=True)
            continue
        print(f"[{i}/{len(todo)}] {src.stem}: "
              + (f"built in {time.monotonic() - t0:.0f} s" if status == "built" else "fresh, skipped")
              + f" -> {os.path.relpath(page)}", flush=True)
        if a.full and page_mode(page) == "full":
            pub = publish_page(page, out, a.publish.resolve())
            print(f"[{i}/{len(todo)}] {src.stem}: published ({pub.stat().st_size / 1e6:.1f} MB) -> "
                  f"{os.path.relpath(pub)}", flush=True)
    t0 = time.monotonic()
    try:
        built = build_pages(out)
    except Exception as e:  # a page that does not render, `autophoto --help` failing
        print(f"pages: FAILED {type(e).__name__}: {e}", file=sys.stderr, flush=True)
        return 1
    print(f"pages: {len(built)} built in {time.monotonic() - t0:.1f} s -> {os.path.relpath(out / 'docs')}", flush=True)
    index = build_index(out, sources)
    print(f"index: {os.path.relpath(index)}", flush=True)
    if failed:
        print(f"docs: {len(failed)} notebook(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
