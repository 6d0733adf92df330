"""The public names: ``import autophoto`` and each subpackage list what they export (``__all__``,
``dir()``), every listed name resolves, the light packages stay light, and every public class
says what it is (a docstring)."""

from __future__ import annotations

import ast
import importlib
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "autophoto"
PACKAGES = ("autophoto", "autophoto.world", "autophoto.aesthetics", "autophoto.env", "autophoto.agents",
            "autophoto.evaluation", "autophoto.runtime", "autophoto.viz")
MAIN = {"autophoto.env": ("AutoPhotoEnv", "EnvConfig", "RewardConfig", "BatchedAutoPhotoVecEnv"),
        "autophoto.aesthetics": ("AestheticNet", "Scorer", "load_weights", "TrainConfig", "Rater", "Panel"),
        "autophoto.agents": ("AgentConfig", "load_agent", "Greedy", "KeyFrame", "ImitationAgent"),
        "autophoto.world": ("Scene", "make_scene"),
        "autophoto.runtime": ("PolicyPhotographer", "MujocoBody"),
        "autophoto.viz": ("filmstrip", "topdown_map", "open_visualizer"),
        "autophoto": ("make_scene", "AutoPhotoEnv", "EnvConfig", "load_agent", "PolicyPhotographer", "evaluate")}


@pytest.mark.parametrize("name", PACKAGES)
def test_every_exported_name_resolves_and_dir_lists_it(name):
    mod = importlib.import_module(name)
    assert mod.__all__ and len(set(mod.__all__)) == len(mod.__all__), f"{name}.__all__ repeats a name"
    for n in mod.__all__:
        assert getattr(mod, n) is not None, f"{name}.{n}"
        # a name that is also a submodule would turn into the module once that is imported
        assert importlib.util.find_spec(f"{name}.{n}") is None if not n.startswith("__") else True, \
            f"{name}.{n} is both an export and a submodule"
    shown = dir(mod)
    assert set(mod.__all__) <= set(shown), sorted(set(mod.__all__) - set(shown))
    for n in MAIN.get(name, ()):
        assert n in mod.__all__, f"{n} not exported by {name}"
        exec(f"from {name} import {n}", {})  # noqa: S102 - the import a user writes


def test_dir_hides_the_init_helpers():
    import autophoto
    import autophoto.env

    for mod in (autophoto, autophoto.env):
        assert not {"os", "sys", "warnings", "exports", "annotations", "_gym"} & set(dir(mod))
    assert "env" in dir(autophoto)  # an imported subpackage is shown


def test_the_package_and_its_light_parts_do_not_import_torch():
    code = ("import sys, autophoto, autophoto.world, autophoto.aesthetics, autophoto.agents, autophoto.viz; "
            "dir(autophoto); dir(autophoto.aesthetics); "
            "print(','.join(m for m in ('torch', 'stable_baselines3', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"imported eagerly: {out.stdout.strip()}"


def test_unknown_names_raise_attribute_error_naming_the_module():
    import autophoto.agents

    with pytest.raises(AttributeError, match="'autophoto.agents' has no attribute 'Grredy'"):
        autophoto.agents.Grredy  # noqa: B018


def test_every_public_class_has_a_docstring():
    missing = []
    for path in sorted(PKG.rglob("*.py")):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_") and not ast.get_docstring(node):
                missing.append(f"{path.relative_to(PKG.parent)}:{node.lineno} {node.name}")
    assert not missing, "public classes without a docstring:\n" + "\n".join(missing)
