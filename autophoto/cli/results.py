"""``autophoto breakdown`` (Table II per family, mood, palette...) and ``autophoto compare``
(runs from the same starts, paired): what is read from ``evaluate --json`` files."""

import dataclasses
import json
from pathlib import Path
from typing import Annotated, ClassVar

import tyro

from ._base import Command, names


def _write(path, obj, label: str) -> None:
    from ..runs import write_text

    write_text(Path(path), json.dumps(obj, indent=1))
    print(f"{label}: {Path(path).resolve()}")


@dataclasses.dataclass(frozen=True)
class Breakdown(Command):
    """Table II of an evaluate --json file per family, lighting mood, palette..."""

    results: str
    """an `autophoto evaluate --json` file"""
    by: str = "family,mood"
    """comma-separated keys to group by (family, mood, palette, sparse..., scene)"""
    methods: str | None = None
    """comma-separated methods; unset: every method in the file"""
    behaviour: bool = False
    """how the episodes went instead: distance from the start, captures from the start spot, room changes, unchanged headings, share of turns"""
    json: str | None = None
    """write the rows as JSON here"""

    OUTPUTS: ClassVar[dict] = {"json": "file"}

    def run(self) -> int:
        from ..evaluation import breakdown as B
        from ..evaluation.protocol import canonical_method
        from ..evaluation.results import read_results

        methods = [canonical_method(m) for m in names(self.methods)] if self.methods else None
        res = read_results(self.results, methods)
        if self.behaviour:
            rows = B.behaviour(res, by=self.by, methods=methods)
            print(B.behaviour_markdown(rows, by=self.by))
        else:
            rows = B.breakdown(res, by=self.by, methods=methods)
            print(B.breakdown_markdown(rows, by=self.by))
        if self.json:
            _write(self.json, {"by": self.by, "results": str(self.results), "rows": rows}, "breakdown")
        return 0


@dataclasses.dataclass(frozen=True)
class Compare(Command):
    """paired comparison of evaluate --json files from the same starts (which lever matters)"""

    results: tyro.conf.Positional[Annotated[tuple[str, ...], tyro.conf.arg(metavar="RESULTS.json")]]
    """`autophoto evaluate --json` files of the same protocol; the first is the base"""
    names: str | None = None
    """comma-separated row names; unset: the files' stems"""
    method: str = "autophoto"
    """the method compared"""
    json: str | None = None
    """write the rows as JSON here"""

    OUTPUTS: ClassVar[dict] = {"json": "file"}

    def run(self) -> int:
        from ..evaluation.paired import compare, compare_markdown, read_runs

        runs, method = read_runs(self.results, names(self.names), self.method)
        rows = compare(runs, method=method)
        print(compare_markdown(rows))
        if self.json:
            _write(self.json, {"method": self.method, "results": dict(zip(runs, self.results)), "rows": rows},
                   "comparison")
        return 0
