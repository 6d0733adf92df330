"""Shared fixtures of the test suite.

The world fixtures build every scene, navigator and renderer once per session: a scene
takes ~0.1 s to generate, a renderer ~0.5 s to compile and set up GL.
"""

from __future__ import annotations

import math
import shutil
import signal

import pytest

# import autophoto before mujoco: the package picks the headless MUJOCO_GL backend on import
import autophoto  # noqa: F401

# A few representative homes: a 5-room and a 4-room apartment, a 4-zone loft.
APARTMENT_KEYS = (("apartments", 3), ("apartments", 1000))
LOFT_KEY = ("lofts", 2000)
WORLD_KEYS = APARTMENT_KEYS + (LOFT_KEY,)

SKIN_OFFSET_M = 0.052  # wall coverings (the visible wall planes) sit this far from the wall line


@pytest.fixture(autouse=True)
def _sigint_handler_restored():
    """``autophoto.cli.main`` ignores SIGINT once it has answered a Ctrl-C (the process is
    winding down); in-process tests of that must not leave the rest of the run deaf to Ctrl-C."""
    before = signal.getsignal(signal.SIGINT)
    yield
    if signal.getsignal(signal.SIGINT) is not before:
        signal.signal(signal.SIGINT, before)


@pytest.fixture(scope="session")
def split_scene_errors():
    """``{(family, seed): error text}`` of the split scenes that failed to generate."""
    return {}


@pytest.fixture(scope="session")
def split_scenes(split_scene_errors):
    """Every scene of every named split that generates, keyed by (family, seed).

    A scene that raises is left out and recorded in ``split_scene_errors`` (asserted
    empty by test_world_scenes.py::test_all_split_scenes_generate), so one broken seed
    does not hide the checks of the others.
    """
    from autophoto.world import SPLITS, make_scene

    out = {}
    for fam, seeds in SPLITS.values():
        for s in seeds:
            try:
                out[fam, s] = make_scene(fam, s)
            except Exception as exc:  # noqa: BLE001 - reported by the generation test
                split_scene_errors[fam, s] = f"{type(exc).__name__}: {exc}"
    return out


@pytest.fixture(scope="session")
def world_scene():
    """``world_scene(family, seed)``: the scene, generated once per session."""
    from autophoto.world import make_scene

    cache = {}

    def get(family, seed):
        if (family, seed) not in cache:
            cache[family, seed] = make_scene(family, seed)
        return cache[family, seed]

    return get


@pytest.fixture(scope="session")
def world_navigator(world_scene):
    """``world_navigator(family, seed, radius=AGENT_RADIUS_M)``: a Navigator, built once."""
    from autophoto.constants import AGENT_RADIUS_M
    from autophoto.world.navigation import Navigator

    cache = {}

    def get(family, seed, radius=AGENT_RADIUS_M):
        key = (family, seed, float(radius))
        if key not in cache:
            cache[key] = Navigator(world_scene(family, seed), radius=radius)
        return cache[key]

    return get


@pytest.fixture(scope="session")
def world_renderer(world_scene):
    """``world_renderer(family, seed, width, height)``: a Renderer, created once.

    The renderers are closed at the end of the session in creation order.
    """
    from autophoto.world.render import Renderer

    cache = {}

    def get(family, seed, width, height):
        key = (family, seed, width, height)
        if key not in cache:
            cache[key] = Renderer(world_scene(family, seed), width, height)
        return cache[key]

    yield get
    for r in cache.values():
        r.close()


def clear_wall_spots(scene, dist, half_width=0.4):
    """Poses about ``dist`` m in front of a bare stretch of wall, facing it squarely.

    A stretch is bare when the wall line is solid there (no doorway or window within
    ``half_width`` + 0.1 m) and no object other than wall, floor, ceiling or rug has an
    axis-aligned box in the corridor between the camera and the wall, at any height.
    Returns ``[(pose, skin_distance, room_name, side)]`` where ``skin_distance`` is the
    exact distance from the (snapped) camera to the visible wall plane.
    """
    from autophoto.world.navigation import Pose

    plan = scene.plan
    blockers = [o for o in scene.objects if o.category not in ("wall", "floor", "ceiling", "rug")]
    out = []
    for room in scene.rooms:
        lx0, ly0, lx1, ly1 = room.line_rect
        x0, y0, x1, y1 = room.rect
        # side: (line axis, line coord, interior span along it, inward direction, yaw facing the wall)
        sides = {
            "N": ("x", ly1, (x0, x1), -1, 90),
            "S": ("x", ly0, (x0, x1), +1, 270),
            "E": ("y", lx1, (y0, y1), -1, 0),
            "W": ("y", lx0, (y0, y1), +1, 180),
        }
        for side, (axis, line, (lo, hi), inward, yaw) in sides.items():
            skin = line + inward * SKIN_OFFSET_M
            holes = [(o.a, o.b) for o in plan.openings if o.axis == axis and abs(o.coord - line) < 1e-6]
            holes += [(w.a, w.b) for w in plan.windows if w.axis == axis and abs(w.coord - line) < 1e-6]
            solid = [(w.a, w.b) for w in plan.walls if w.axis == axis and abs(w.coord - line) < 1e-6]
            k0 = math.ceil((lo + half_width + 0.1) / 0.05)
            k1 = math.floor((hi - half_width - 0.1) / 0.05)
            for k in range(k0, k1 + 1):
                t = round(k * 0.05, 2)
                a, b = t - half_width, t + half_width
                if not any(wa <= a and b <= wb for wa, wb in solid):
                    continue
                if any(min(b + 0.1, hb) > max(a - 0.1, ha) for ha, hb in holes):
                    continue
                cam = skin + inward * dist
                pose = Pose(t, cam, yaw) if axis == "x" else Pose(cam, t, yaw)
                cam = pose.y if axis == "x" else pose.x
                p0, p1 = sorted((cam - inward * 0.1, skin))
                if axis == "x":
                    box = (a, p0, b, p1)
                else:
                    box = (p0, a, p1, b)
                if any(o.aabb[0] < box[2] and box[0] < o.aabb[3] and o.aabb[1] < box[3] and box[1] < o.aabb[4]
                       for o in blockers):
                    continue
                out.append((pose, abs(skin - cam), room.name, side))
    return out


@pytest.fixture(scope="session")
def wall_spots():
    """``wall_spots(scene, dist, half_width=0.4)``: see :func:`clear_wall_spots`."""
    return clear_wall_spots


# -- the tiny aesthetic model and a bank folder, shared by the env, agent and evaluation tests --
@pytest.fixture(scope="module")
def scorer():
    """A tiny, randomly initialised aesthetic model (seeded: the same weights in every module,
    made afresh per module as the modules' own fixtures were, so the torch RNG they leave is too)."""
    import torch

    from autophoto.aesthetics.model import ModelPreset, Scorer, make_model

    torch.manual_seed(0)
    return Scorer(make_model(ModelPreset("tiny", 8, 32)))


@pytest.fixture(scope="module")
def bank_dir(tmp_path_factory):
    """A view-bank cache folder per test module."""
    return tmp_path_factory.mktemp("banks")


# -- the shipped chain, for the runtime tests (module-scoped: each module gets its own objects) --
@pytest.fixture(scope="module")
def shipped_scorer():
    """The shipped aesthetic model as a Scorer."""
    from autophoto.env.photo_env import default_scorer

    return default_scorer()


@pytest.fixture(scope="module")
def agent():
    """The shipped AutoPhoto agent."""
    from autophoto.agents.ppo import load_agent

    return load_agent()


@pytest.fixture(scope="module")
def imitation():
    """The shipped imitation policy (as an evaluation method)."""
    from autophoto.evaluation.methods import make_method

    return make_method("imitation")


def render_frames(key, size: int, seed: int, n: int = 10) -> list:
    """``n`` RGB frames of scene ``key`` at seeded random navigable poses."""
    import numpy as np

    from autophoto.world.navigation import Navigator
    from autophoto.world.render import Renderer
    from autophoto.world.scenes import make_scene

    scene = make_scene(*key)
    nav = Navigator(scene)
    rng = np.random.default_rng(seed)
    with Renderer(scene, size, size) as r:
        return [r.render_rgb(nav.sample_pose(rng)) for _ in range(n)]


def corrupted_copy(src, folder):
    """A copy of the shipped file ``src`` and its card in ``folder``, with the file's middle byte
    flipped: what a damaged download looks like to ``verify_artifact``."""
    import shutil
    from pathlib import Path

    src = Path(src)
    copy = Path(folder) / src.name
    shutil.copyfile(src, copy)
    shutil.copyfile(src.with_suffix(".json"), copy.with_suffix(".json"))
    data = bytearray(copy.read_bytes())
    data[len(data) // 2] ^= 0xFF
    copy.write_bytes(bytes(data))
    return copy


# -- leftovers of killed runs (autophoto._io's marked temporaries) ------------------------------
def dead_pid() -> int:
    """The id of a process that has exited."""
    import subprocess
    import sys

    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def stale_temp_name(kind: str, target: str, reused: bool = False) -> str:
    """The name of a marked temporary of ``target`` that a killed autophoto process left: its
    writer has exited, or (``reused``) its pid is now another live process's (this one's, with
    another start time)."""
    import os

    from autophoto._io import host_id, process_start

    pid = os.getpid() if reused else dead_pid()
    start = (process_start(pid) - 5000) if reused else 1234567
    return f".autophoto-{kind}-{host_id()}-{pid}-{start}-dead0001.{target}"


def stale_temp_dir(parent, kind: str, target: str, reused: bool = False):
    """A marked temporary folder (its owner record inside) that a killed run left in ``parent``."""
    import json

    from autophoto._io import MARK_FILE, host_id, parse_temp

    d = parent / stale_temp_name(kind, target, reused)
    d.mkdir(parents=True)
    t = parse_temp(d.name)
    (d / MARK_FILE).write_text(json.dumps({"made_by": "autophoto", "what": "test", "host": host_id(),
                                           "pid": t["pid"], "start": t["start"]}))
    (d / "half.bin").write_bytes(b"half")
    return d


# -- the docs tool and the CLI's errors ---------------------------------------------------------
@pytest.fixture(scope="module")
def docs():
    """``tools/docs.py`` imported as a module (it is a script, not part of the package)."""
    import importlib.util
    import sys
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("docs_tool", Path(__file__).resolve().parents[1] / "tools" / "docs.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    yield mod
    sys.modules.pop(spec.name, None)


def usage_error(argv, capsys) -> str:
    """The error of a command line the parser refuses (exit 2, one ``autophoto: error: ...`` line)."""
    return cli_error(argv, capsys, one_line=True)


def cli_error(argv, capsys, one_line: bool = False) -> str:
    """The ``autophoto: error: ...`` of ``argv`` (exit 2, no traceback; ``one_line``: nothing else)."""
    from autophoto import cli

    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "autophoto: error: " in err and "Traceback" not in err
    if one_line:
        assert len(err.strip().splitlines()) == 1, err
    return err


# ------------------------------------------------------------------------------ helpers tests of several folders share
#: the scene of the capture tests (viz, cli)
CAPTURE_KEY = ("apartments", 1000)
#: headless chromium, for the real-browser tests (None: not installed)
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


class ScriptedAgent:
    """Turns left 10 twice, moves forward, then captures (the PPOAgent ``act`` API)."""

    name = "scripted"

    def act(self, obs, state, episode_start):
        import numpy as np

        k = 0 if episode_start[0] else state + 1
        return np.array([[5, 5, 0, 3][min(k, 3)]]), k


def screenshot(html, png, size=(1000, 700)):
    """``html`` rendered by headless chromium (WebGL through SwiftShader) as an RGB array."""
    import subprocess

    import cv2

    cmd = [CHROMIUM, "--headless=new", "--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
           f"--window-size={size[0]},{size[1]}", "--virtual-time-budget=15000", f"--screenshot={png}",
           f"file://{html}"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert png.exists(), f"chromium wrote no screenshot (rc {out.returncode}):\n{out.stderr[-2000:]}"
    return cv2.imread(str(png))[:, :, ::-1]
