"""MUJOCO_GL selection and the error when no OpenGL backend works."""

from __future__ import annotations

import os
import subprocess
import sys


def _run(code: str, **env):
    e = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    e.update(env)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, timeout=120)


def test_import_selects_egl_when_unset():
    r = _run("import os, autophoto; print(os.environ['MUJOCO_GL'])")
    assert r.returncode == 0 and r.stdout.strip() == "egl"


def test_user_choice_is_kept():
    r = _run("import os, autophoto; print(os.environ['MUJOCO_GL'])", MUJOCO_GL="glfw")
    assert r.stdout.strip() == "glfw"


def test_warns_when_mujoco_was_imported_first():
    r = _run("import warnings; warnings.simplefilter('always'); import mujoco, autophoto")
    assert "mujoco was imported before autophoto" in r.stderr


def test_missing_gl_library_names_the_library_and_the_fix():
    code = (
        "import autophoto\n"
        "from autophoto.world import make_scene\n"
        "from autophoto.world.render import Renderer, RenderError\n"
        "try:\n"
        "    Renderer(make_scene('apartments', 0), 16, 16)\n"
        "except RenderError as e:\n"
        "    print('ERR', e)\n"
    )
    r = _run(code, MUJOCO_GL="osmesa")  # libOSMesa is not installed on our machines
    if "ERR" not in r.stdout:
        # the machine has a working OSMesa: then rendering must simply work
        assert r.returncode == 0, r.stderr
        return
    assert "MUJOCO_GL=osmesa" in r.stdout and "libOSMesa" in r.stdout and "apt install" in r.stdout
