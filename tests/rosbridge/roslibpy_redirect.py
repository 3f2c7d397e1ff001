"""A pytest plugin for roslibpy's own test suite: its tests dial ``127.0.0.1:9090`` (the rosbridge default);
this sends them to the port in ``$MRSCHED_ROSBRIDGE_PORT`` instead (loaded with ``-p roslibpy_redirect``).
``test_ws_headers`` serves its own WebSocket on the fixed port 9000; that goes to a free port, so two runs
(one per transport) never collide. When the session is over (its report and JUnit XML written), the process
exits at once: upstream's tests leave non-daemon threads running (twisted's reactor, test_ws_headers' server),
which would otherwise keep the interpreter waiting for them at shutdown."""

from __future__ import annotations

import os
import socket
import sys

import roslibpy.ros
import websockets

_PORT = int(os.environ["MRSCHED_ROSBRIDGE_PORT"])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


_MOVED = {9090: _PORT, 9000: _free_port()}
_init = roslibpy.ros.Ros.__init__
_serve = websockets.serve


def _redirected(self, host, port=None, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003
    port = _MOVED.get(port, port)
    if isinstance(host, str) and ":9090" in host:  # Ros("ws://127.0.0.1:9090")
        host = host.replace(":9090", f":{_PORT}")
    _init(self, host, port, *args, **kwargs)


def _serve_moved(handler, host=None, port=None, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003
    return _serve(handler, host, _MOVED.get(port, port), *args, **kwargs)


roslibpy.ros.Ros.__init__ = _redirected
websockets.serve = _serve_moved


_status = {"exit": 0}


def pytest_sessionfinish(session, exitstatus) -> None:  # noqa: ANN001
    _status["exit"] = int(exitstatus)


def pytest_unconfigure(config) -> None:  # noqa: ANN001
    """Runs after every other plugin's session end (the JUnit XML is written by then)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(_status["exit"])
