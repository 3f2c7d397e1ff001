"""A pytest plugin for roslibpy's own test suite: its tests dial ``127.0.0.1:9090`` (the rosbridge default);
this sends them to the port in ``$MRSCHED_ROSBRIDGE_PORT`` instead (loaded with ``-p roslibpy_redirect``)."""

from __future__ import annotations

import os

import roslibpy.ros

_PORT = int(os.environ["MRSCHED_ROSBRIDGE_PORT"])
_init = roslibpy.ros.Ros.__init__


def _redirected(self, host, port=None, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003
    if port == 9090:
        port = _PORT
    if isinstance(host, str) and ":9090" in host:  # Ros("ws://127.0.0.1:9090")
        host = host.replace(":9090", f":{_PORT}")
    _init(self, host, port, *args, **kwargs)


roslibpy.ros.Ros.__init__ = _redirected
