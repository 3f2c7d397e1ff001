"""One WebSocket client in the hub: its bounded outgoing queue, its subscriptions' options, its fragments.

The queue holds payloads (see :mod:`mrsched.rosbridge.wire`) with a key saying what may be dropped: replies
(key ``None``) never are; messages of non-latched topics (``("pub", topic)``) go oldest-first when the queue
is full; a latched topic's message (``("latch", topic)``) replaces its own older queued copy. A client that
lets replies pile up past a hard limit (4 × the queue) is disconnected, so nobody grows a backlog.

A subscription's ``throttle_rate`` (ms) and ``queue_length`` are applied here, per client and topic: at most
one message per ``throttle_rate`` goes out, the newest ``max(queue_length, 1)`` of those published in between
wait for their turn and older ones are dropped. Without a throttle, ``queue_length`` bounds how many of the
topic's messages may sit unsent in this client's queue.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from mrsched.rosbridge import status
from mrsched.rosbridge.wire import Payload, ProtocolError

if TYPE_CHECKING:
    from mrsched.rosbridge.hub import Hub

log = logging.getLogger("mrsched.rosbridge.hub")

Key = tuple[str, str] | None
MAX_FRAGMENT_SETS = 16  # incomplete incoming fragment sets kept per connection (oldest dropped)


@dataclass
class SubOptions:
    """What one ``subscribe`` (one id) asked for."""

    throttle_ms: float = 0.0
    queue_length: int = 0
    fragment_size: int | None = None
    compression: str = "none"


@dataclass
class Subscription:
    """A client's subscription to one topic: the union of its subscribe ids, one copy of each message.

    As in rosbridge_suite, several ids merge to the smallest throttle, the largest queue length, the smallest
    fragment size, and the compression of the latest subscribe.
    """

    spelling: str  # the client's spelling of the topic name
    ids: dict[str | None, SubOptions] = field(default_factory=dict)
    last_sent: float = float("-inf")  # monotonic seconds
    pending: deque[tuple[Payload, Key]] = field(default_factory=deque)
    timer: asyncio.TimerHandle | None = None
    latest: str = "none"

    def options(self) -> SubOptions:
        opts = list(self.ids.values()) or [SubOptions()]
        frag = [o.fragment_size for o in opts if o.fragment_size]
        return SubOptions(throttle_ms=min(o.throttle_ms for o in opts),
                          queue_length=max(o.queue_length for o in opts),
                          fragment_size=min(frag) if frag else None, compression=self.latest)

    def cancel(self) -> None:
        if self.timer is not None:
            self.timer.cancel()
            self.timer = None
        self.pending.clear()


class Connection:
    """One WebSocket client's state in the hub: its outgoing queue and what it owns."""

    def __init__(self, hub: Hub, cid: str, max_queue: int) -> None:
        self.hub = hub
        self.id = cid
        self.max_queue = max_queue
        self.hard_limit = 4 * max_queue
        self.queue: deque[tuple[Payload, Key]] = deque()
        self.wakeup = asyncio.Event()
        self.closed = False
        self.dropped = 0
        self.advertised: set[str] = set()
        self.services: set[str] = set()
        self.actions: set[str] = set()
        self.tasks: set[asyncio.Task] = set()
        self.fragments: dict[str, tuple[int, dict[int, str]]] = {}
        self.status_level = status.DEFAULT  # what it hears of its own ops (set_level)
        self._rest: list[str | bytes] = []  # frames of a fragmented payload not yet handed out

    # -- outgoing queue (loop thread only) --------------------------------------------------------
    def push(self, payload: Payload, key: Key = None, limit: int | None = None) -> None:
        """Queue one payload; ``limit`` caps how many payloads with this ``key`` may wait (queue_length)."""
        if self.closed:
            return
        q = self.queue
        if key is not None and key[0] == "latch":
            self._drop_first(lambda k: k == key)
        elif key is not None and limit is not None and limit > 0:
            while sum(1 for _, k in q if k == key) >= limit and self._drop_first(lambda k: k == key):
                pass
        if len(q) >= self.max_queue:  # drop the oldest message of a non-latched topic
            self._drop_first(lambda k: k is not None and k[0] == "pub")
        if len(q) >= self.hard_limit:
            log.warning("client %s is not reading its replies; disconnecting it", self.id)
            self.closed = True
            q.clear()
        else:
            q.append((payload, key))
        self.wakeup.set()

    def _drop_first(self, match: Any) -> bool:
        for i, (_, k) in enumerate(self.queue):
            if match(k):
                del self.queue[i]
                self.dropped += 1
                return True
        return False

    def deliver(self, sub: Subscription, payload: Payload, key: Key) -> None:
        """Send a topic message to this subscriber, honouring its throttle and queue length."""
        opts = sub.options()
        if opts.throttle_ms <= 0 or self.hub.loop is None:
            self.push(payload, key, limit=opts.queue_length)
            return
        now = time.monotonic()
        wait = sub.last_sent + opts.throttle_ms / 1000.0 - now
        if wait <= 0 and not sub.pending:
            sub.last_sent = now
            self.push(payload, key)
            return
        sub.pending.append((payload, key))
        while len(sub.pending) > max(opts.queue_length, 1):
            sub.pending.popleft()
            self.dropped += 1
        if sub.timer is None:
            sub.timer = self.hub.loop.call_later(max(wait, 0.0), self._release, sub)

    def _release(self, sub: Subscription) -> None:
        sub.timer = None
        if self.closed or not sub.pending:
            return
        payload, key = sub.pending.popleft()
        sub.last_sent = time.monotonic()
        self.push(payload, key)
        if sub.pending and self.hub.loop is not None:
            sub.timer = self.hub.loop.call_later(sub.options().throttle_ms / 1000.0, self._release, sub)

    async def next_frames(self) -> tuple[str | bytes, ...] | None:
        """The frames of the next payload to send, or ``None`` once the connection is closed."""
        while not self.queue:
            if self.closed:
                return None
            self.wakeup.clear()
            await self.wakeup.wait()
        payload = self.queue.popleft()[0]
        return payload if isinstance(payload, tuple) else (payload,)

    async def next_message(self) -> str | bytes | None:
        """The next frame to send (fragments one by one), or ``None`` once closed (kept for older callers)."""
        if self._rest:
            return self._rest.pop(0)
        frames = await self.next_frames()
        if frames is None:
            return None
        self._rest = list(frames[1:])
        return frames[0]

    # -- incoming fragments -------------------------------------------------------------------------
    def add_fragment(self, msg: dict[str, Any], max_bytes: int) -> str | None:
        """Store one incoming ``fragment`` op; returns the joined text once every piece has arrived."""
        fid, data, num, total = msg.get("id"), msg.get("data"), msg.get("num"), msg.get("total")
        if not isinstance(fid, str | int) or isinstance(fid, bool):
            raise ProtocolError(f"fragment: id must be a string, got {fid!r}")
        if not isinstance(data, str):
            raise ProtocolError("fragment: data must be a string")
        for name, v in (("num", num), ("total", total)):
            if isinstance(v, bool) or not isinstance(v, int):
                raise ProtocolError(f"fragment: {name} must be an integer, got {v!r}")
        if not 0 <= num < total:
            raise ProtocolError(f"fragment: num {num} is outside 0..{total - 1}")
        key = str(fid)
        entry = self.fragments.get(key)
        if entry is None:
            if len(self.fragments) >= MAX_FRAGMENT_SETS:
                oldest = next(iter(self.fragments))
                del self.fragments[oldest]
                log.warning("client %s: incomplete fragments %s dropped", self.id, oldest)
            entry = self.fragments[key] = (total, {})
        if entry[0] != total:
            del self.fragments[key]
            raise ProtocolError(f"fragment {key}: total changed from {entry[0]} to {total}")
        entry[1][num] = data
        if sum(len(d) for d in entry[1].values()) > max_bytes:
            del self.fragments[key]
            raise ProtocolError(f"fragmented message {key} exceeds the {max_bytes} limit")
        if len(entry[1]) < total:
            return None
        del self.fragments[key]
        return "".join(entry[1][i] for i in range(total))
