"""The connected clients: who may connect (the connection cap, the ``Origin`` rule), lookup by id, and what a
client hears about its own ops (``status`` messages, rate-limited with the log lines about it)."""

from __future__ import annotations

import asyncio
import itertools
import logging
from collections.abc import Callable, Iterator
from typing import Any

from mrsched.rosbridge.connection import Connection
from mrsched.rosbridge.limits import Limits, OriginPolicy
from mrsched.rosbridge.status import status_frame, wanted

log = logging.getLogger("mrsched.rosbridge.hub")


class Refused(Exception):
    """A WebSocket handshake the hub does not accept (too many clients, an origin not allowed)."""


class Clients:
    """Every connection of the hub, by id."""

    def __init__(self, limits: Limits, loop: Callable[[], asyncio.AbstractEventLoop | None]) -> None:
        self.limits = limits
        self.origins = OriginPolicy()
        self._loop = loop
        self._conns: dict[str, Connection] = {}
        self._ids = itertools.count(1)

    def __len__(self) -> int:
        return len(self._conns)

    def __iter__(self) -> Iterator[Connection]:
        return iter(list(self._conns.values()))

    def get(self, cid: str) -> Connection | None:
        return self._conns.get(cid)

    def connect(self, origin: str | None = None, host: str | None = None) -> Connection:
        """Admit a new client, or raise :class:`Refused` with the reason."""
        if not self.origins.allowed(origin, host):
            raise Refused(f"origin {origin!r} is not allowed (mrsched serve --allow-origin adds one)")
        if len(self._conns) >= self.limits.max_connections:
            raise Refused(f"{len(self._conns)} clients are connected, the limit")
        conn = Connection(f"c{next(self._ids)}", self.limits, self._loop)
        self._conns[conn.id] = conn
        log.debug("client %s connected", conn.id)
        return conn

    def remove(self, conn: Connection) -> bool:
        """Forget ``conn``; False if it was already gone."""
        if self._conns.pop(conn.id, None) is None:
            return False
        conn.closed = True
        conn.wakeup.set()
        return True

    def status(self, conn: Connection, level: str, text: str, mid: Any = None, *,
               unsolicited: bool = False) -> None:
        """Tell ``conn`` about its own op with a ``status`` message, if it asked for that level (set_level).

        ``unsolicited``: also heard by a client that never sent ``set_level`` (a frame the server could not
        read, an op dropped by the rate limit), unless it set its level to ``none``.
        """
        if wanted(conn.status_level, level) or (unsolicited and not conn.level_set):
            conn.push(status_frame(level, text, mid), ("pub", "status"))  # droppable, as any non-latched message

    def refuse(self, conn: Connection, level: str, text: str, mid: Any = None, *, unsolicited: bool = False,
               log_level: int = logging.ERROR) -> None:
        """Log and tell ``conn`` that one of its ops was refused, at most ``reports_per_s`` times a second
        (the rest are counted and said with the next report), so a flood of bad frames costs no flood of lines."""
        held = conn.may_report()
        if held is None:
            return
        if held:
            text = f"{text} (and {held} more not reported)"
        log.log(log_level, "client %s: %s", conn.id, text)
        self.status(conn, level, text, mid, unsolicited=unsolicited)
