"""`make lab` starts JupyterLab on 127.0.0.1 with the notebooks (as root too), serves the notebook
listing and a notebook through its HTTP API, and stops cleanly on SIGTERM."""

from __future__ import annotations

import json
import os
import secrets
import signal
import socket
import subprocess
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(url: str, token: str):
    req = urllib.request.Request(url, headers={"Authorization": f"token {token}"})
    with urllib.request.urlopen(req, timeout=10) as r:  # noqa: S310 - a localhost URL we built
        return r.status, r.read()


@pytest.mark.slow
def test_make_lab_serves_the_notebooks_on_localhost_and_stops(tmp_path):
    port, token = _free_port(), secrets.token_hex(16)
    args = f"--port={port} --no-browser --ServerApp.token={token} --ServerApp.port_retries=0"
    env = {**os.environ, "JUPYTER_RUNTIME_DIR": str(tmp_path / "rt"), "JUPYTER_CONFIG_DIR": str(tmp_path / "cfg")}
    proc = subprocess.Popen(["make", "-s", "lab", f"LAB_ARGS={args}"], cwd=ROOT, env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline, listing = time.monotonic() + 120, None
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                status, body = _get(f"http://127.0.0.1:{port}/api/contents", token)
                listing = json.loads(body)
                break
            except (urllib.error.URLError, ConnectionError, OSError):
                time.sleep(0.5)
        assert listing is not None, f"JupyterLab did not answer on 127.0.0.1:{port}:\n" + (
            proc.stdout.read() if proc.poll() is not None else "(still running)")
        names = {c["name"] for c in listing["content"]}
        assert {"02_mujoco_scenes.ipynb", "05_baselines_evaluation.ipynb"} <= names, names
        status, body = _get(f"http://127.0.0.1:{port}/api/contents/02_mujoco_scenes.ipynb", token)
        nb = json.loads(body)["content"]
        assert status == 200 and nb["nbformat"] == 4 and len(nb["cells"]) > 5
        status, body = _get(f"http://127.0.0.1:{port}/lab", token)
        assert status == 200 and b"JupyterLab" in body
        # bound to the loopback interface only: another local address of this machine is refused
        with socket.socket() as s:
            s.settimeout(2)
            try:
                outside = socket.gethostbyname(socket.gethostname())
            except OSError:
                outside = None
            if outside and not outside.startswith("127."):
                assert s.connect_ex((outside, port)) != 0, f"JupyterLab answers on {outside}"
    finally:
        os.killpg(proc.pid, signal.SIGTERM)  # what a terminal closing or a process manager sends: a clean stop
        try:
            proc.wait(timeout=90)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            raise
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", port)) != 0, "JupyterLab still listens after it was stopped"
