"""The package's layers (the README's "Layout", the architecture map), checked over the AST so that pytest enforces them too:
every import of an autophoto module, at module level or inside a function, goes downwards

    cli > reproduce > bench > viz > evaluation > runtime > agents > env > aesthetics > world > leaves

(a module may import its own layer; the leaves, ``_io``, ``cards``, ``constants``, ``versions``, ``paths`` and
``errors``, ``runs``, and the package root are usable by all). The same order is the import-linter contract
in pyproject.toml, which ``make lint`` runs.
"""

from __future__ import annotations

import ast
import functools
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "autophoto"
LAYERS = ("cli", "reproduce", "bench", "viz", "evaluation", "runtime", "agents", "env", "aesthetics", "world")
LEAVES = ("_io", "cards", "_lazy", "_proc", "_progress", "constants", "versions", "paths", "errors", "runs")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _targets(node, module: str, is_pkg: bool) -> list[str]:
    """The autophoto modules an Import / ImportFrom node names (relative imports resolved)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name.split(".")[0] == "autophoto"]
    base = module.split(".") if is_pkg else module.split(".")[:-1]
    if node.level:
        base = base[: len(base) - (node.level - 1)]
        full = ".".join(base + ([node.module] if node.module else []))
    else:
        full = node.module or ""
    if full.split(".")[0] != "autophoto":
        return []
    # `from .evaluation import names`: names is a module; `from .. import __version__`: an attribute
    return [f"{full}.{a.name}" if _is_module(f"{full}.{a.name}") else full for a in node.names]


def _is_module(name: str) -> bool:
    path = ROOT.joinpath(*name.split("."))
    return path.with_suffix(".py").exists() or (path / "__init__.py").exists()


@functools.cache
def package_imports() -> tuple[tuple[str, str, int], ...]:
    """``((importer, imported, line), ...)`` of every import of an autophoto module in the package."""
    out = []
    for path in sorted(PKG.rglob("*.py")):
        module = _module_name(path)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import | ast.ImportFrom):
                out += [(module, t, node.lineno) for t in _targets(node, module, path.name == "__init__.py")]
    return tuple(out)


def layer_of(module: str) -> str | None:
    """'autophoto.env.vector' -> 'env'; the package root -> None."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def rank(layer: str | None) -> int:
    """Higher is higher up; the leaves and the root are below every layer."""
    if layer is None or layer in LEAVES:
        return -1
    return len(LAYERS) - LAYERS.index(layer)


def back_edges(imports) -> list[str]:
    return [f"{a} -> {b} (line {line})" for a, b, line in imports
            if rank(layer_of(a)) < rank(layer_of(b))]


def test_the_scan_sees_function_level_and_relative_imports():
    imports = package_imports()
    assert len(imports) > 150
    # a function-level relative import (cli's commands import their layers inside the function)
    assert any(a == "autophoto.cli.evaluate" and b == "autophoto.evaluation.protocol" for a, b, _ in imports)
    assert ("autophoto.viz.evaluation", "autophoto.evaluation.names") in {(a, b) for a, b, _ in imports}


def test_every_top_level_module_has_a_layer():
    tops = {p.stem for p in PKG.glob("*.py") if p.stem != "__init__"} | {
        p.name for p in PKG.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert tops - set(LAYERS) - set(LEAVES) == set(), "place the new module in LAYERS / LEAVES and pyproject.toml"


def test_no_back_edges():
    assert back_edges(package_imports()) == []


def test_the_check_catches_a_back_edge():
    assert back_edges([("autophoto.agents.imitation", "autophoto.evaluation.protocol", 1)])
    assert back_edges([("autophoto.evaluation.protocol", "autophoto.viz.figures", 1)])
    assert back_edges([("autophoto.evaluation.capture", "autophoto.viz.figures", 1)])  # no longer excused
    assert back_edges([("autophoto.constants", "autophoto.world.scenes", 1)])
    assert not back_edges([("autophoto.viz.evaluation", "autophoto.evaluation.names", 1),
                           ("autophoto.world.render", "autophoto", 1), ("autophoto.env.vector", "autophoto._io", 1)])


def test_leaves_import_no_layer():
    bad = [(a, b) for a, b, _ in package_imports() if layer_of(a) in LEAVES and layer_of(b) not in (None, *LEAVES)]
    assert bad == []


def test_names_is_a_leaf_of_evaluation():
    """viz reads the methods' names and the paper's rows from evaluation.names, which imports nothing."""
    assert [b for a, b, _ in package_imports() if a == "autophoto.evaluation.names"] == []


def test_the_import_linter_contract_is_this_order():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]
    (contract,) = cfg["contracts"]
    assert contract["type"] == "layers" and contract["containers"] == ["autophoto"] and contract["exhaustive"]
    layers = [layer.strip("()") for layer in contract["layers"]]
    assert layers[:-1] == list(LAYERS)
    assert {m.strip().strip("()") for m in layers[-1].split(":")} == set(LEAVES)
    assert "ignore_imports" not in contract  # no back edge is excused


def test_lint_imports_passes():
    exe = Path(sys.executable).with_name("lint-imports")
    if not exe.exists():
        pytest.fail(f"{exe} is missing: `make install` installs import-linter (environment.txt)")
    r = subprocess.run([str(exe), "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]


def test_readme_layout_names_every_top_level_module():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    layout = text[text.index("## Layout"):text.index("\n## ", text.index("## Layout") + 1)]
    missing = [p.name for p in sorted(PKG.iterdir())
               if (p.suffix == ".py" and p.stem != "__init__" and p.name not in layout)
               or ((p / "__init__.py").exists() and f"{p.name}/" not in layout)]
    assert missing == [], f"README's Layout section lacks {missing}"
    assert "world -> aesthetics -> env -> agents -> runtime -> evaluation" in layout
