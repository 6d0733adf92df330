"""``pip install .`` gives a working package: pyproject.toml declares every distribution the package
imports at run time, and a fresh venv (no system site-packages) built from the repository with the
pins of environment.txt as constraints imports autophoto.env and autophoto.agents.ppo and runs the
CLI. The constraints keep pip on the pinned torch (the CPU wheel on our machines; an unpinned
``torch`` can pull a multi-GB CUDA build)."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# import name -> distribution, where they differ
DISTRIBUTION = {"cv2": "opencv-python-headless", "sb3_contrib": "sb3-contrib",
                "stable_baselines3": "stable-baselines3", "zmq": "pyzmq", "PIL": "pillow"}
# imported only where present, each behind a try/except ImportError
OPTIONAL = {"tensorboard"}


def _requirement_name(req: str) -> str:
    for sep in "<>=!~;[ ":
        req = req.split(sep, 1)[0]
    return req.strip().lower().replace("_", "-")


def declared(extras: bool = False) -> dict[str, str]:
    """[project] dependencies (with ``extras``: and every optional-dependencies group's)."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    deps = list(project["dependencies"])
    if extras:
        deps += [d for group in project.get("optional-dependencies", {}).values() for d in group]
    return {_requirement_name(d): d for d in deps}


def imported_distributions() -> set[str]:
    """The third-party distributions the package's modules import (module- and function-level)."""
    tops = set()
    for path in (ROOT / "autophoto").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                tops |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                tops.add(node.module.split(".")[0])
    third = tops - set(sys.stdlib_module_names) - {"autophoto"} - OPTIONAL
    return {DISTRIBUTION.get(t, t).lower().replace("_", "-") for t in third}


def test_every_runtime_import_is_declared():
    missing = imported_distributions() - set(declared(extras=True))
    assert missing == set(), f"add {sorted(missing)} to [project] dependencies in pyproject.toml"


def test_optional_imports_are_guarded():
    """A distribution declared only as an extra (e.g. onnxruntime) is imported only inside a
    function (never at module level), so ``import autophoto...`` works without it."""
    extras_only = set(declared(extras=True)) - set(declared())
    assert extras_only, "expected optional extras in pyproject.toml"
    for path in (ROOT / "autophoto").rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in tree.body:  # module level only
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else [])
            for n in names:
                top = n.split(".")[0]
                dist = DISTRIBUTION.get(top, top).lower().replace("_", "-")
                assert dist not in extras_only, f"{path}: {n} imported at module level"


def test_dependencies_have_ranges_and_the_pins_satisfy_them():
    from packaging.requirements import Requirement

    pins = {}
    for line in (ROOT / "environment.txt").read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            name, version = line.split("==")
            pins[name.strip().lower().replace("_", "-")] = version.strip()
    for name, text in declared().items():
        req = Requirement(text)
        assert str(req.specifier), f"{text}: give a range"
        assert name in pins, f"{name} has no pin in environment.txt"
        assert req.specifier.contains(pins[name], prereleases=True), f"{name}=={pins[name]} is outside {text}"
    for core in ("torch", "gymnasium", "stable-baselines3", "sb3-contrib", "scipy", "numpy", "mujoco"):
        assert core in declared(), core


def _copy_repo(dest: Path) -> Path:
    src = dest / "autophoto-src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(ROOT / "autophoto", src / "autophoto", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return src


@pytest.fixture
def venv(tmp_path):
    """A fresh venv's folder (removed afterwards: it holds ~1.6 GB)."""
    yield tmp_path / "venv"
    shutil.rmtree(tmp_path / "venv", ignore_errors=True)


@pytest.mark.slow
def test_pip_install_in_a_fresh_venv(tmp_path, venv):
    src = _copy_repo(tmp_path)
    base = getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    r = subprocess.run([str(py), "-m", "pip", "install", "--disable-pip-version-check", "-q",
                        "-c", str(ROOT / "environment.txt"), str(src)],
                       env=env, capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    probe = ("import autophoto, autophoto.env, autophoto.agents.ppo, torch; "
             "print(autophoto.__file__); print(torch.__version__)")
    r = subprocess.run([str(py), "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    where, torch_version = r.stdout.split()[-2:]
    assert Path(where).is_relative_to(venv), where  # the installed copy, not the checkout
    assert torch_version.startswith("2.13.0"), torch_version  # the pinned build, not a newer CUDA one
    r = subprocess.run([str(venv / "bin" / "autophoto"), "--help"], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0 and "evaluate" in r.stdout, r.stdout + r.stderr
