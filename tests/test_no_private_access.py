"""No module of the package reaches into another module's private attributes.

An AST walk over every ``autophoto/**.py`` finds attribute accesses ``obj._name`` (one leading
underscore, not a dunder) where ``obj`` is not ``self`` / ``cls`` and ``_name`` is not defined in
the same module (a function, class or method of that name, a ``self._name`` / ``cls._name``
assignment, or a module-level name). Such an access crosses a module boundary: the other
module's public API is the way in. Third-party privates the code must touch are listed below,
each with its reason.
"""

from __future__ import annotations

import ast
from pathlib import Path

import autophoto

PACKAGE = Path(autophoto.__file__).resolve().parent

# (module path relative to the package, "obj._name" as written): why it is allowed
ALLOWED = {
    ("aesthetics/model.py", "t._version"): "torch: a tensor's in-place version counter (no public API); "
                                           "Scorer.hash uses it to notice changed weights",
    ("agents/network.py", "model._n_updates"): "stable-baselines3: the update counter a resumed run restores "
                                               "(saved and restored by checkpoints; no public API)",
    ("viz/_meshcat_server.py", "os._exit"): "stdlib: the viewer server process exits at once when its event "
                                            "loop did not stop in time",
}


def _defined_names(tree: ast.Module) -> set[str]:
    names: set[str] = set()
    for node in tree.body:  # module-level names
        targets = node.targets if isinstance(node, ast.Assign) else \
            [node.target] if isinstance(node, (ast.AnnAssign, ast.AugAssign)) else []
        for t in targets:
            names.update(n.id for n in ast.walk(t) if isinstance(n, ast.Name))
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif (isinstance(node, ast.Attribute) and isinstance(node.ctx, (ast.Store, ast.Del))
              and isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
            names.add(node.attr)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)  # dataclass fields
    return names


def private_accesses(source: str) -> list[tuple[int, str]]:
    """``[(line, "obj._name")]`` of the accesses to other modules' private attributes in ``source``."""
    tree = ast.parse(source)
    defined = _defined_names(tree)
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Attribute):
            continue
        name = node.attr
        if not name.startswith("_") or name.startswith("__") or name in defined:
            continue
        if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
            continue
        out.append((node.lineno, ast.unparse(node)))
    return sorted(out)


def _package_accesses() -> dict[tuple[str, str], list[int]]:
    found: dict[tuple[str, str], list[int]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        for line, expr in private_accesses(path.read_text(encoding="utf-8")):
            found.setdefault((rel, expr), []).append(line)
    return found


def test_no_module_touches_another_modules_privates():
    found = _package_accesses()
    stale = sorted(set(ALLOWED) - set(found))
    assert not stale, f"allow-listed accesses no longer in the code (remove them from ALLOWED): {stale}"
    bad = {k: v for k, v in found.items() if k not in ALLOWED}
    assert not bad, "private attributes of other modules accessed (use or add a public API):\n" + "\n".join(
        f"  autophoto/{rel}:{','.join(map(str, lines))}: {expr}" for (rel, expr), lines in sorted(bad.items()))


def test_the_checker_finds_what_it_should():
    src = (
        "import os\n"
        "_CACHE = {}\n"
        "class A:\n"
        "    def __init__(self):\n"
        "        self._mine = 1\n"
        "    def _helper(self):\n"
        "        return self._mine\n"
        "def f(env, other):\n"
        "    env._obs.copy()\n"              # another module's private: found
        "    env._start_idx = 0\n"           # a write counts too
        "    other._mine\n"                  # defined here (A's attribute): allowed
        "    other._helper()\n"              # a method of this module: allowed
        "    _CACHE.clear()\n"               # a module-level private name, not an attribute
        "    return env.__class__, os.path\n"
    )
    assert private_accesses(src) == [(9, "env._obs"), (10, "env._start_idx")]


def test_env_users_go_through_the_public_api():
    """The agents, the evaluation protocol and the soak use the env's public contract (obs,
    set_start_states, load_scene, prefetch, the observer) rather than its privates."""
    found = _package_accesses()
    env_privates = ("_obs", "_start_idx", "_finish_move", "_info", "_observe", "_observe_batch", "_observe_many",
                    "_load_scene", "_closed")
    for (rel, expr), lines in found.items():
        assert not expr.endswith(env_privates), f"autophoto/{rel}:{lines}: {expr}"


def private_imports(source: str) -> list[tuple[int, str]]:
    """``from M import _name`` lines: a private name taken from another module."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
    return out


def test_no_module_imports_another_modules_privates():
    found = {str(f.relative_to(PACKAGE)): private_imports(f.read_text()) for f in sorted(PACKAGE.rglob("*.py"))}
    found = {k: v for k, v in found.items() if v}
    assert not found, found
    assert private_imports("from .layout import _room_side_of, WALL_T\nimport os\n") == [(1, "_room_side_of")]
