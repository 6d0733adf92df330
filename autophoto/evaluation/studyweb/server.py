"""Running the study's web app: uvicorn on a socket bound before any long work, in the
foreground (``autophoto study serve``), in a thread of this process (``autophoto study
simulate``) or as a child process tied to its parent (:func:`spawn_server`).

* The socket is bound to ``127.0.0.1`` unless a host is given (``--host``; the command warns).
  It is bound first, so a port in use fails at once, before any photograph is rendered.
* A server started as a child dies with its parent: ``--parent-pid PID`` arms Linux's
  parent-death signal (SIGTERM when the parent exits, however it died) and, on any platform, a
  thread that stops the server once the parent pid is gone (checked every 0.5 s).
* Connections are bounded (``limit_concurrency``), idle keep-alive connections closed after 5 s,
  request bodies limited by :class:`~autophoto.evaluation.studyweb.app.BodyLimit`.
* The access log (uvicorn's: client, request line, status) never shows a session token: the
  path segment after ``/s/`` is printed as ``<session>`` and a query string as ``?<query>``
  (:class:`RedactTokens`); uvicorn logs no header, so no cookie.
"""

from __future__ import annotations

import contextlib
import ipaddress
import logging
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from ..._proc import set_death_signal
from ...errors import InputError, OperationError

LOOPBACK = "127.0.0.1"
MAX_CONNECTIONS = 256
WATCH_INTERVAL_S = 0.5
STOP_GRACE_S = 3.0
SERVING = re.compile(r"serving the study on (http://\S+)")


def bind(host: str = LOOPBACK, port: int = 0) -> socket.socket:
    """A listening TCP socket on ``host:port`` (0: a free port), or a ValueError naming the
    address and what to do."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as e:
        raise InputError(f"--host {host}: not an address of this machine ({e.strerror}); use 127.0.0.1 (the "
                         "default), or this machine's LAN address / 0.0.0.0 to open the study on the network") from None
    family, kind, proto, _, addr = infos[0]
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(addr)
    except OSError as e:
        sock.close()
        why = "is in use" if e.errno in (98, 48) else f"cannot be bound ({e.strerror})"
        raise InputError(f"port {port} on {host} {why}; give another --port (0 picks a free one)") from None
    sock.listen(128)
    sock.setblocking(False)
    return sock


def is_loopback(sock: socket.socket) -> bool:
    """Whether ``sock`` is bound to a loopback address (127.0.0.0/8, ::1): this machine only."""
    try:
        return ipaddress.ip_address(sock.getsockname()[0].split("%")[0]).is_loopback
    except ValueError:
        return False


def served_hosts(host: str) -> list[str]:
    """The names a server bound to ``host`` is reached by besides the loopback ones (for
    :class:`~autophoto.evaluation.studyweb.app.HostCheck`): ``host`` itself, and for 0.0.0.0 /
    :: this machine's host names (a LAN address typed as such is always accepted)."""
    names = [host]
    if host in ("0.0.0.0", "::", ""):
        with contextlib.suppress(OSError):
            names += [socket.gethostname(), socket.getfqdn()]
    return [n for n in names if n]


def url_of(sock: socket.socket) -> str:
    host, port = sock.getsockname()[:2]
    shown = LOOPBACK if host in ("0.0.0.0", "::") else host
    return f"http://{'[' + shown + ']' if ':' in shown else shown}:{port}/"


_SESSION_IN_PATH = re.compile(r"(/s/)[^/?#\s]+")


def redact(path: str) -> str:
    """A request path as the access log shows it: no session token, no query string."""
    path, query, _ = str(path).partition("?")
    return _SESSION_IN_PATH.sub(r"\1<session>", path) + ("?<query>" if query else "")


class RedactTokens(logging.Filter):
    """On ``uvicorn.access``: the request path of each record through :func:`redact`."""

    def filter(self, record: logging.LogRecord) -> bool:
        args = record.args
        if isinstance(args, tuple) and len(args) >= 3 and isinstance(args[2], str):
            record.args = (*args[:2], redact(args[2]), *args[3:])
        elif isinstance(record.msg, str):
            record.msg = redact(record.msg) if "/s/" in record.msg else record.msg
        return True


def make_server(app, log_level: str = "info", access_log: bool = True):
    """A ``uvicorn.Server`` for ``app`` (run it with ``server.run(sockets=[sock])``); its access
    log without session tokens (:class:`RedactTokens`)."""
    import uvicorn

    config = uvicorn.Config(app, log_level=log_level, access_log=access_log, limit_concurrency=MAX_CONNECTIONS,
                            timeout_keep_alive=5, lifespan="off", server_header=False)
    access = logging.getLogger("uvicorn.access")  # configured by uvicorn.Config: filter it afterwards
    if not any(isinstance(f, RedactTokens) for f in access.filters):
        access.addFilter(RedactTokens())
    return uvicorn.Server(config)


class InProcessServer:
    """The app served from a thread of this process on ``127.0.0.1`` and a free port, for as long
    as the ``with`` block lasts: ``with InProcessServer(app) as s: ... s.url``."""

    def __init__(self, app, host: str = LOOPBACK, port: int = 0, start_timeout: float = 30.0):
        self.sock = bind(host, port)
        self.url = url_of(self.sock)
        self.app = app
        self.server = make_server(app, log_level="warning", access_log=False)
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.sock]},
                                       name="autophoto-study-server", daemon=True)
        self.start_timeout = float(start_timeout)

    def __enter__(self):
        self.thread.start()
        t0 = time.monotonic()
        while not self.server.started:
            if not self.thread.is_alive():
                raise OperationError("the study server stopped while starting")
            if time.monotonic() - t0 > self.start_timeout:
                raise OperationError(f"the study server did not start within {self.start_timeout:.0f} s")
            time.sleep(0.01)
        return self

    def __exit__(self, *exc):
        self.server.should_exit = True
        self.thread.join(timeout=10)
        self.sock.close()
        study = getattr(self.app, "study", None)
        if study is not None and not self.thread.is_alive():
            study.close()
        return False


# ------------------------------------------------------------------------------ tied to the parent
def tie_to_parent(parent_pid: int, server) -> None:
    """End this process with its parent ``parent_pid``: the death signal (Linux), and a watch
    thread that asks ``server`` to stop (and kills the process if it has not stopped within
    :data:`STOP_GRACE_S`) once the parent is gone. Call it from the main thread."""
    set_death_signal(signal.SIGTERM)
    if os.getppid() != int(parent_pid):  # the parent died before the death signal was armed
        raise SystemExit(0)

    def watch() -> None:
        while os.getppid() == int(parent_pid):
            time.sleep(WATCH_INTERVAL_S)
        server.should_exit = True
        time.sleep(STOP_GRACE_S)
        os.kill(os.getpid(), signal.SIGKILL)  # it did not stop in time (every judgement is committed already)

    threading.Thread(target=watch, name="autophoto-study-parent-watch", daemon=True).start()


def spawn_server(args: list[str], timeout: float = 120.0, env: dict | None = None) -> tuple[subprocess.Popen, str]:
    """Start ``autophoto study serve ARGS`` as a child process tied to this one (``--parent-pid``)
    and return it with the URL it serves once it listens. Stop it with ``proc.terminate()``; it
    also ends when this process dies. A server that exits or prints no URL within ``timeout``
    seconds: RuntimeError with its last output."""
    root = str(Path(__file__).resolve().parents[3])
    env = dict(os.environ if env is None else env)
    env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    env.setdefault("PYTHONUNBUFFERED", "1")
    cmd = [sys.executable, "-u", "-m", "autophoto.cli", "study", "serve", *args, "--parent-pid", str(os.getpid())]
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=env)
    lines: queue.Queue = queue.Queue()
    started = threading.Event()

    def pump() -> None:  # reads the child's output for as long as it runs (a full pipe would block it)
        for line in proc.stdout:
            if not started.is_set():
                lines.put(line)
        lines.put(None)

    threading.Thread(target=pump, name="autophoto-study-server-output", daemon=True).start()
    tail, t0 = [], time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            line = lines.get(timeout=0.2)
        except queue.Empty:
            continue
        if line is None:
            break
        tail = (tail + [line])[-40:]
        m = SERVING.search(line)
        if m:
            started.set()
            return proc, m.group(1)
    with contextlib.suppress(ProcessLookupError):
        proc.kill()
    proc.wait(timeout=10)
    raise OperationError(f"the study server did not start (exit code {proc.returncode}); its output:\n{''.join(tail)}")


__all__ = ["bind", "url_of", "is_loopback", "served_hosts", "redact", "RedactTokens", "make_server", "InProcessServer", "tie_to_parent", "spawn_server", "LOOPBACK"]
