"""One WebSocket client in the hub: its bounded outgoing queue, its subscriptions' options, its fragments.

The queue holds payloads (see :mod:`mrsched.rosbridge.wire`) with a key saying what may be dropped: replies
(key ``None``) never are; messages of non-latched topics (``("pub", topic)``) go oldest-first when the queue
is full; a latched topic's message (``("latch", topic)``) replaces its own older queued copy. The queue is
counted in payloads, bytes and frames (a fragmented payload is many frames), each with its bound in
:class:`~mrsched.rosbridge.limits.Limits`. A client that lets replies pile up past a bound (4 × the payload
bound, or the byte or frame bound) is disconnected, so nobody grows a backlog.

A subscription's ``throttle_rate`` (ms) and ``queue_length`` are applied here, per client and topic: at most
one message per ``throttle_rate`` goes out, the newest ``max(queue_length, 1)`` of those published in between
wait for their turn and older ones are dropped. Without a throttle, ``queue_length`` bounds how many of the
topic's messages may sit unsent in this client's queue.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mrsched.rosbridge import status
from mrsched.rosbridge.fragments import FragmentSets
from mrsched.rosbridge.limits import Limits, TokenBucket
from mrsched.rosbridge.wire import Payload

log = logging.getLogger("mrsched.rosbridge.hub")

Key = tuple[str, str] | None
LoopGetter = Callable[[], "asyncio.AbstractEventLoop | None"]


def payload_size(payload: Payload) -> tuple[int, int]:
    """(bytes, frames) of one payload."""
    if isinstance(payload, tuple):
        return sum(len(f) for f in payload), len(payload)
    return len(payload), 1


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
    """One WebSocket client's state in the hub: its outgoing queue, what it owns, its rate buckets."""

    def __init__(self, cid: str, limits: Limits, loop: LoopGetter = lambda: None) -> None:
        self.id = cid
        self.limits = limits
        self.max_queue = limits.max_queue
        self.hard_limit = 4 * limits.max_queue
        self._loop = loop
        self.queue: deque[tuple[Payload, Key]] = deque()
        self.queued_bytes = 0
        self.queued_frames = 0
        self._keys: Counter[Key] = Counter()
        self.wakeup = asyncio.Event()
        self.closed = False
        self.close_reason = ""
        self.dropped = 0
        self.advertised: set[str] = set()
        self.services: set[str] = set()
        self.actions: set[str] = set()
        self.tasks: set[asyncio.Task] = set()
        self.fragments = FragmentSets(limits)
        self.status_level = status.DEFAULT  # what it hears of its own ops (set_level)
        self.level_set = False  # whether it sent set_level (until then it hears only unsolicited errors)
        self.frame_bucket = TokenBucket(limits.frame_rate, limits.frame_burst)  # paces reading its socket
        self.publish_bucket = TokenBucket(limits.publish_rate, limits.publish_burst)
        self.call_bucket = TokenBucket(limits.call_rate, limits.call_burst)
        self._reports = TokenBucket(limits.reports_per_s, 2 * limits.reports_per_s)
        self.unreported = 0  # reports over the report rate, said with the next one
        self._rest: list[str | bytes] = []  # frames of a fragmented payload not yet handed out

    @property
    def loop(self) -> asyncio.AbstractEventLoop | None:
        return self._loop()

    def may_report(self) -> int | None:
        """None if a report (status and log line) about this client is over its rate (it is counted);
        else how many were held back since the last one."""
        if not self._reports.take():
            self.unreported += 1
            return None
        n, self.unreported = self.unreported, 0
        return n

    # -- outgoing queue (loop thread only) --------------------------------------------------------
    def _over(self) -> bool:
        lim = self.limits
        return self.queued_bytes > lim.max_queue_bytes or self.queued_frames > lim.max_queue_frames

    def push(self, payload: Payload, key: Key = None, limit: int | None = None) -> None:
        """Queue one payload; ``limit`` caps how many payloads with this ``key`` may wait (queue_length)."""
        if self.closed:
            return
        if key is not None and key[0] == "latch":
            self._drop_first(lambda k: k == key)
        elif key is not None and limit is not None and limit > 0:
            while self._keys[key] >= limit and self._drop_first(lambda k: k == key):
                pass
        if len(self.queue) >= self.max_queue:  # drop the oldest message of a non-latched topic
            self._drop_first(lambda k: k is not None and k[0] == "pub")
        size, frames = payload_size(payload)
        if key is None:  # a reply: the work it took paces reading this client's next requests
            self.frame_bucket.charge(max(frames, size // 2048) - 1)
        self.queue.append((payload, key))
        self._keys[key] += 1
        self.queued_bytes += size
        self.queued_frames += frames
        while self._over() and self._drop_first(lambda k: k is not None and k[0] == "pub"):
            pass
        if len(self.queue) > self.hard_limit or self._over():
            self.close(f"not reading its replies ({len(self.queue)} messages, {self.queued_bytes} bytes, "
                       f"{self.queued_frames} frames unsent)")
            return
        self.wakeup.set()

    def close(self, reason: str) -> None:
        """Stop this connection: its queue goes, the server closes the socket."""
        if not self.closed:
            log.warning("client %s: %s; disconnecting it", self.id, reason)
        self.closed = True
        self.close_reason = reason
        self.queue.clear()
        self._keys.clear()
        self.queued_bytes = self.queued_frames = 0
        self.wakeup.set()

    def _take(self, i: int) -> Payload:
        payload, key = self.queue[i]
        del self.queue[i]
        self._keys[key] -= 1
        size, frames = payload_size(payload)
        self.queued_bytes -= size
        self.queued_frames -= frames
        return payload

    def _drop_first(self, match: Any) -> bool:
        for i, (_, k) in enumerate(self.queue):
            if match(k):
                self._take(i)
                self.dropped += 1
                return True
        return False

    def deliver(self, sub: Subscription, payload: Payload, key: Key) -> None:
        """Send a topic message to this subscriber, honouring its throttle and queue length."""
        opts = sub.options()
        loop = self.loop
        if opts.throttle_ms <= 0 or loop is None:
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
            sub.timer = loop.call_later(max(wait, 0.0), self._release, sub)

    def _release(self, sub: Subscription) -> None:
        sub.timer = None
        if self.closed or not sub.pending:
            return
        payload, key = sub.pending.popleft()
        sub.last_sent = time.monotonic()
        self.push(payload, key)
        loop = self.loop
        if sub.pending and loop is not None:
            sub.timer = loop.call_later(sub.options().throttle_ms / 1000.0, self._release, sub)

    async def next_frames(self) -> tuple[str | bytes, ...] | None:
        """The frames of the next payload to send, or ``None`` once the connection is closed."""
        while not self.queue:
            if self.closed:
                return None
            self.wakeup.clear()
            await self.wakeup.wait()
        if self.closed:
            return None
        payload = self._take(0)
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
