"""meshcat's server, bound to 127.0.0.1 only and tied to the life of the process that started it.

Run by :class:`autophoto.viz.meshcat_viz.MeshcatSession` as::

    python -u -P -m autophoto.viz._meshcat_server --parent-pid PID [--death-signal]

It reuses upstream meshcat's ``ZMQWebSocketBridge`` (the zmq REP socket, the tornado app that serves the
viewer and its websocket) with two differences:

- every socket is bound to 127.0.0.1: the zmq socket on ``tcp://127.0.0.1:6000+`` (upstream's default
  host) and the web app (static viewer and websocket, one socket) on ``127.0.0.1:7000+``; upstream's
  ``app.listen(port)`` passes no address, so tornado binds ``0.0.0.0`` and ``[::]``;
- it exits when its parent dies: with ``--death-signal`` (Linux) the kernel sends it SIGTERM when the
  parent thread that started it exits, however the parent died (SIGKILL included); on every platform a
  watch thread compares ``os.getppid()`` with ``--parent-pid`` every 0.5 s and stops the server once the
  parent is gone (it was re-parented).

It prints ``zmq_url=...`` and ``web_url=...`` on stdout, as upstream's server does, once both sockets are
listening. Only meshcat, the standard library and the leaf :mod:`autophoto._proc` are imported.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
import time
import warnings

from .._proc import set_death_signal

#: The only address any socket of the server is bound to.
HOST = "127.0.0.1"
#: Seconds between two looks at the parent pid.
WATCH_INTERVAL_S = 0.5
#: Seconds the event loop gets to stop cleanly before the watch thread ends the process.
STOP_GRACE_S = 2.0


def watch_parent(parent_pid: int, on_orphaned, interval: float = WATCH_INTERVAL_S) -> threading.Thread:
    """Start a daemon thread that calls ``on_orphaned()`` once ``os.getppid()`` is no longer ``parent_pid``."""

    def run() -> None:
        while os.getppid() == parent_pid:
            time.sleep(interval)
        on_orphaned()

    t = threading.Thread(target=run, name="meshcat-parent-watch", daemon=True)
    t.start()
    return t


def _loopback_bridge(zs):
    """A subclass of meshcat's ``ZMQWebSocketBridge`` whose web app listens on :data:`HOST` only."""

    class LoopbackBridge(zs.ZMQWebSocketBridge):
        def __init__(self):
            super().__init__(zmq_url=None, host=HOST)

        def make_app(self):
            app = super().make_app()
            listen = app.listen

            def listen_loopback(port, address=None, **kwargs):
                if address not in (None, HOST):
                    raise ValueError(f"the meshcat server listens on {HOST} only, not {address!r}")
                return listen(port, address=HOST, **kwargs)

            app.listen = listen_loopback
            return app

    return LoopbackBridge


def _parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m autophoto.viz._meshcat_server", description=__doc__.split("\n")[0])
    p.add_argument("--parent-pid", type=int, required=True, help="exit once this process is no longer the parent")
    p.add_argument("--death-signal", action="store_true", help="Linux: SIGTERM from the kernel when the parent dies")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    if args.death_signal:
        set_death_signal(signal.SIGTERM)
    if os.getppid() != args.parent_pid:  # the parent died before the death signal was armed
        return 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from meshcat.servers import zmqserver as zs
    bridge = _loopback_bridge(zs)()
    loop = bridge.ioloop

    def stop() -> None:
        with contextlib.suppress(RuntimeError):
            loop.add_callback(loop.stop)
        time.sleep(STOP_GRACE_S)
        os._exit(0)  # the loop did not stop in time

    watch_parent(args.parent_pid, stop)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
