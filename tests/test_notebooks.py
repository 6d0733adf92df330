"""Notebooks are built from notebooks/src/*.py and stored without outputs."""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOOLS = ROOT / "tools"


def test_every_notebook_matches_its_source_and_has_no_outputs():
    sys.path.insert(0, str(TOOLS))
    import nbbuild  # imported here: nbformat takes seconds to import, paid only by this test

    sources = sorted((ROOT / "notebooks" / "src").glob("*.py"))
    assert sources, "no notebook sources"
    for src in sources:
        ipynb = ROOT / "notebooks" / (src.stem + ".ipynb")
        assert ipynb.exists(), f"{ipynb.name} missing: run `make notebooks`"
        stored = json.loads(ipynb.read_text())
        built = nbbuild.build(src.read_text())
        def text(src):
            return "".join(src) if isinstance(src, list) else src

        assert [text(c["source"]) for c in stored["cells"]] == [c["source"] for c in built.cells], (
            f"{ipynb.name} differs from {src.name}: edit the source and run `make notebooks`")
        for c in stored["cells"]:
            if c["cell_type"] == "code":
                assert c["outputs"] == [] and c["execution_count"] is None
        assert stored["metadata"]["kernelspec"]["name"] == "python3"


def test_every_notebook_has_a_source():
    for nb in (ROOT / "notebooks").glob("*.ipynb"):
        assert (ROOT / "notebooks" / "src" / (nb.stem + ".py")).exists(), nb.name
