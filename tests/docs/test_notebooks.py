"""Notebooks are built by jupytext from the percent-format sources notebooks/src/*.py
(`make notebooks`) and stored without outputs."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _cells(nb) -> list[tuple[str, str, dict]]:
    return [(c.cell_type, c.source, dict(c.metadata)) for c in nb.cells]


def test_every_notebook_is_what_jupytext_makes_of_its_source_without_outputs():
    import jupytext  # imported here: nbformat takes seconds to import, paid only by this test
    import nbformat

    sources = sorted((ROOT / "notebooks" / "src").glob("*.py"))
    assert sources, "no notebook sources"
    for src in sources:
        ipynb = ROOT / "notebooks" / (src.stem + ".ipynb")
        assert ipynb.exists(), f"{ipynb.name} missing: run `make notebooks`"
        stored = nbformat.read(ipynb, as_version=4)
        nbformat.validate(stored)
        built = jupytext.read(src)
        assert built.cells and built.cells[0].cell_type == "markdown", f"{src.name}: not read as percent cells"
        # the cells, their types and their metadata (jupytext's cell options: tags ...); ids are the .ipynb's
        assert _cells(stored) == _cells(built), (
            f"{ipynb.name} differs from {src.name}: edit the source and run `make notebooks`")
        for c in stored.cells:
            if c.cell_type == "code":
                assert c.outputs == [] and c.execution_count is None, f"{ipynb.name}: outputs stored"
        assert stored.metadata["kernelspec"]["name"] == "python3"


def test_every_notebook_has_a_source():
    for nb in (ROOT / "notebooks").glob("*.ipynb"):
        assert (ROOT / "notebooks" / "src" / (nb.stem + ".py")).exists(), nb.name
