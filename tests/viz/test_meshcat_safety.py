"""The meshcat server listens on 127.0.0.1 only and dies with the process that started it (real processes).

Linux only: the listening sockets are read from /proc and the server's death signal is Linux's.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlparse

import pytest

from autophoto.viz import meshcat_viz as mv

pytest.importorskip("meshcat")
pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc; Linux death signal")

REPO = Path(__file__).resolve().parents[2]
#: Seconds within which the server must be gone after its parent is killed.
DEATH_DEADLINE_S = 5.0

# A child that holds a session the way `autophoto scenes show`, `capture` and `tour` do
# (`with mv.open_visualizer() as session: ...`), reports the server and then works on.
CHILD = """
import time
from autophoto.viz import meshcat_viz as mv
with mv.open_visualizer() as session:
    print(session.server_proc.pid, session.web_url, session.zmq_url, flush=True)
    time.sleep(120)
"""
# The same, with the session opened by a worker thread that has ended before the server is used: Linux's
# death signal (which follows the starting *thread*) must not have been armed, the parent-pid watch ends it.
CHILD_THREAD = """
import threading, time
from autophoto.viz import meshcat_viz as mv
box = {}
t = threading.Thread(target=lambda: box.update(session=mv.open_visualizer()))
t.start()
t.join()
time.sleep(0.3)
session = box["session"]
assert session.server_proc.poll() is None, "the server died with the thread that started it"
assert "<html" in session.vis.static_html().lower()  # the server outlived the thread and answers
print(session.server_proc.pid, session.web_url, session.zmq_url, flush=True)
time.sleep(120)
"""


# --------------------------------------------------------------------------- helpers


def _hex_addr(h: str) -> str:
    """An address of /proc/net/tcp{,6} (32-bit words in host byte order) as text."""
    raw = bytes.fromhex(h)
    raw = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
    return str(ipaddress.ip_address(raw))


def _listening(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every TCP socket of process ``pid`` in the LISTEN state."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        with contextlib.suppress(OSError):
            link = os.readlink(fd)
            if link.startswith("socket:["):
                inodes.add(link[8:-1])
    found = []
    for table in ("tcp", "tcp6"):
        path = Path(f"/proc/{pid}/net/{table}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            cols = line.split()
            if cols[3] == "0A" and cols[9] in inodes:  # 0A: TCP_LISTEN
                addr, port = cols[1].split(":")
                found.append((_hex_addr(addr), int(port, 16)))
    return found


def _connects(host: str, port: int, timeout: float = 2.0) -> bool:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.settimeout(timeout)
        try:
            s.connect((host, port))
        except (ConnectionRefusedError, TimeoutError, OSError):
            return False
    return True


def _other_addresses() -> list[str]:
    """This host's non-loopback addresses (IPv4 and IPv6, no link-local)."""
    found = set()
    with contextlib.suppress(OSError):
        found.add(socket.gethostbyname(socket.gethostname()))
    try:
        import psutil

        for addrs in psutil.net_if_addrs().values():
            found.update(a.address for a in addrs if a.family in (socket.AF_INET, socket.AF_INET6))
    except ImportError:  # the address of the default route, no packet sent
        for family, probe in ((socket.AF_INET, "192.0.2.1"), (socket.AF_INET6, "2001:db8::1")):
            with contextlib.suppress(OSError), socket.socket(family, socket.SOCK_DGRAM) as s:
                s.connect((probe, 9))
                found.add(s.getsockname()[0])
    out = []
    for a in found:
        with contextlib.suppress(ValueError):
            ip = ipaddress.ip_address(a.split("%")[0])
            if not (ip.is_loopback or ip.is_link_local or ip.is_unspecified):
                out.append(str(ip))
    return sorted(out)


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie waiting for init to reap it has closed its sockets: not alive)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
    return state not in ("Z", "X")


def _kill_leftover(pid: int) -> None:
    """Never leave a server behind, whatever the code under test did."""
    for kill in (lambda: os.killpg(pid, signal.SIGKILL), lambda: os.kill(pid, signal.SIGKILL)):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            kill()


def _port(url: str) -> int:
    return int(urlparse(url).port)


# --------------------------------------------------------------------------- bound addresses


def test_every_server_socket_is_on_loopback_only():
    with mv.MeshcatSession() as session:
        pid = session.server_proc.pid
        web, zmq_port = _port(session.web_url), _port(session.zmq_url)
        listening = _listening(pid)
        ports = {p for _, p in listening}
        assert {web, zmq_port} <= ports, listening
        assert all(addr == "127.0.0.1" for addr, _ in listening), f"not loopback-only: {listening}"
        assert session.web_url.startswith("http://127.0.0.1:")
        assert _connects("127.0.0.1", web)
        if socket.has_ipv6:
            assert not _connects("::1", web), "web viewer reachable on [::1] (bound to [::])"


def test_web_viewer_is_unreachable_from_another_address_of_the_host():
    others = _other_addresses()
    if not others:
        pytest.skip("this host has no address besides loopback to try")
    with mv.MeshcatSession() as session:
        web = _port(session.web_url)
        assert _connects("127.0.0.1", web)
        reachable = [a for a in others if _connects(a, web)]
        assert not reachable, f"web viewer on port {web} reachable via {reachable}"


# --------------------------------------------------------------------------- dies with its parent


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


@pytest.mark.slow
@pytest.mark.parametrize("code", [CHILD, CHILD_THREAD], ids=["main-thread", "worker-thread"])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_server_dies_with_its_killed_parent(sig, code):
    child = subprocess.Popen([sys.executable, "-c", code], cwd=REPO, env=_env(), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    server_pid = None
    try:
        line = child.stdout.readline()
        assert line, f"the child did not start a session: {child.stderr.read()[-2000:]}"
        pid_s, web_url, _ = line.split()
        server_pid, web = int(pid_s), _port(web_url)
        assert _alive(server_pid) and _connects("127.0.0.1", web)
        child.send_signal(sig)
        child.wait(timeout=10)
        deadline = time.monotonic() + DEATH_DEADLINE_S
        while time.monotonic() < deadline and (_alive(server_pid) or _connects("127.0.0.1", web, 0.2)):
            time.sleep(0.05)
        assert not _connects("127.0.0.1", web), f"port {web} still open {DEATH_DEADLINE_S} s after {sig.name}"
        assert not _alive(server_pid), f"server {server_pid} outlived its parent's {sig.name}"
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        if server_pid is not None:
            _kill_leftover(server_pid)
        for stream in (child.stdout, child.stderr):
            stream.close()


def test_server_started_for_a_parent_that_is_already_gone_exits_at_once():
    # the window between fork and arming the death signal: the server checks its parent pid afterwards
    r = subprocess.run([sys.executable, "-P", "-m", "autophoto.viz._meshcat_server", "--parent-pid", "1",
                        "--death-signal"], cwd=REPO, env=_env(), capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    assert "web_url" not in r.stdout  # it never listened


def test_server_that_fails_to_start_is_a_clear_error(monkeypatch):
    bad = [sys.executable, "-c", "import sys; print('no port for you', file=sys.stderr); sys.exit(3)"]
    monkeypatch.setattr(mv, "_server_command", lambda: (bad, dict(os.environ)))
    with pytest.raises(RuntimeError, match=r"(?s)exited with code 3.*no port for you.*127\.0\.0\.1"):
        mv.MeshcatSession()


def test_server_that_hangs_at_start_is_stopped_and_reported(monkeypatch):
    hang = [sys.executable, "-c", "import os, time; print(os.getpid(), flush=True); time.sleep(60)"]
    monkeypatch.setattr(mv, "_server_command", lambda: (hang, dict(os.environ)))
    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match=r"(?s)did not report its URLs within 1 s.*its output:\n(\d+)") as err:
        mv._start_server(timeout=1.0)
    assert time.monotonic() - t0 < 10
    pid = int(re.search(r"its output:\n(\d+)", str(err.value)).group(1))
    assert not _alive(pid)
