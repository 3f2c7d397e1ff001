"""A small synchronous rosbridge v2 client (used by the scripted participants and the CLI).

It speaks the same JSON protocol as roslibpy/roslibjs over ``websockets``' threaded client; a reader thread
dispatches ``publish`` messages to subscriber callbacks and ``service_response`` messages to waiting calls.
"""

from __future__ import annotations

import itertools
import json
import threading
from collections.abc import Callable
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect


class RosbridgeError(Exception):
    """A service call answered ``result: false`` (the message is the server's text) or timed out."""


class RosbridgeClient:
    def __init__(self, url: str, *, open_timeout: float = 10.0) -> None:
        self.ws = connect(url, open_timeout=open_timeout, max_size=None).__enter__()
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self._pending: dict[str, tuple[threading.Event, list[Any]]] = {}
        self._subs: dict[str, list[Callable[[dict[str, Any]], None]]] = {}
        self.closed = threading.Event()
        self._reader = threading.Thread(target=self._read, name="rosbridge-client", daemon=True)
        self._reader.start()

    def _send(self, msg: dict[str, Any]) -> None:
        self.ws.send(json.dumps(msg))

    def _read(self) -> None:
        try:
            for raw in self.ws:
                msg = json.loads(raw)
                op = msg.get("op")
                if op == "publish":
                    for cb in list(self._subs.get(msg.get("topic"), ())):
                        cb(msg.get("msg", {}))
                elif op == "service_response":
                    with self._lock:
                        entry = self._pending.pop(msg.get("id"), None)
                    if entry is not None:
                        entry[1].append(msg)
                        entry[0].set()
        except ConnectionClosed:
            pass
        finally:
            self.closed.set()
            with self._lock:
                for ev, _ in self._pending.values():
                    ev.set()

    def call(self, service: str, args: dict[str, Any] | None = None, timeout: float = 10.0) -> dict[str, Any]:
        """Call a service; returns ``values`` or raises :class:`RosbridgeError`."""
        cid = f"call:{next(self._ids)}"
        ev: threading.Event = threading.Event()
        box: list[Any] = []
        with self._lock:
            self._pending[cid] = (ev, box)
        self._send({"op": "call_service", "id": cid, "service": service, "args": args or {}})
        if not ev.wait(timeout) or not box:
            with self._lock:
                self._pending.pop(cid, None)
            raise RosbridgeError(f"{service}: no response within {timeout} s")
        resp = box[0]
        if resp.get("result") is False:
            raise RosbridgeError(f"{service}: {resp.get('values')}")
        return resp.get("values") or {}

    def subscribe(self, topic: str, callback: Callable[[dict[str, Any]], None], type_: str | None = None) -> None:
        self._subs.setdefault(topic, []).append(callback)
        msg = {"op": "subscribe", "topic": topic}
        if type_:
            msg["type"] = type_
        self._send(msg)

    def unsubscribe(self, topic: str) -> None:
        self._subs.pop(topic, None)
        self._send({"op": "unsubscribe", "topic": topic})

    def publish(self, topic: str, msg: dict[str, Any]) -> None:
        self._send({"op": "publish", "topic": topic, "msg": msg})

    def close(self) -> None:
        self.ws.close()
        self._reader.join(5)

    def __enter__(self) -> RosbridgeClient:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
