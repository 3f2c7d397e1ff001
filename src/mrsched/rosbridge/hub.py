"""The rosbridge core: an in-process hub of topics, services and params that speaks rosbridge v2 JSON.

One :class:`Hub` serves every WebSocket connection of a ``mrsched serve`` process and every server-side
"app" plugged into it (the user study; later the warehouse supervisor). Apps use the Python API:

* ``hub.advertise(topic, type, latch=...)`` and ``hub.publish(topic, msg)`` — ``publish`` is thread-safe
  and never blocks: called from a thread other than the hub's event loop it is handed over with
  ``call_soon_threadsafe``.
* ``hub.subscribe(topic, callback)`` — ``callback(msg)`` runs on the loop for every message clients publish.
* ``hub.advertise_service(name, type, handler)`` — ``handler(args, ctx)`` returns (or, if async, resolves
  to) the response ``values`` dict; raising :class:`ServiceError` answers ``result: false`` with its text.
  ``threaded=True`` runs a blocking sync handler in a worker thread.

Every connection has a bounded outgoing queue: messages of non-latched topics are dropped oldest-first
when it is full, messages of latched topics replace their own older queued copy, and replies (service
responses, forwarded calls) are never dropped — a client that lets those pile up past a hard limit is
disconnected. A slow client therefore never grows a backlog and never slows anybody else down.

Protocol notes (docs/rosbridge.md has the full list): names are accepted with or without a leading slash
and echoed in the client's own spelling; ``pkg/msg/Type`` and ``pkg/Type`` name the same type; the hub
never sends ``status`` or ``fragment`` ops; a malformed message is logged and the connection stays open.
"""

from __future__ import annotations

import asyncio
import inspect
import itertools
import json
import logging
import threading
from collections import deque
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import Any

log = logging.getLogger(__name__)

SERVER = "<server>"  # the advertiser/provider id of server-side (Python) code

JsonDict = dict[str, Any]
ServiceHandler = Callable[[JsonDict, "CallContext"], JsonDict | None | Awaitable[JsonDict | None]]


class ServiceError(Exception):
    """Raised by a service handler: the caller gets ``result: false`` with this message as ``values``."""


class ProtocolError(Exception):
    """A client message the hub cannot act on; logged, never fatal to the connection."""


def norm_name(name: Any, what: str = "topic") -> str:
    """Canonical topic/service/param name: a non-empty string with exactly one leading slash."""
    if not isinstance(name, str) or not name.strip("/"):
        raise ProtocolError(f"{what} must be a non-empty string, got {name!r}")
    return "/" + name.lstrip("/")


def norm_type(type_: Any) -> str | None:
    """``pkg/msg/Name``, ``pkg/srv/Name`` and ``pkg/Name`` compare equal; ``None``/``""`` means unknown."""
    if type_ is None or type_ == "":
        return None
    if not isinstance(type_, str):
        raise ProtocolError(f"type must be a string, got {type_!r}")
    parts = type_.strip("/").split("/")
    if len(parts) == 3 and parts[1] in ("msg", "srv", "action"):
        parts = [parts[0], parts[2]]
    return "/".join(parts)


def _reject_constant(name: str) -> Any:
    raise ProtocolError(f"{name} is not JSON (rosbridge clients could not parse it)")


def encode(obj: JsonDict) -> str:
    """Compact ASCII-only JSON (rosbridge clients expect text frames)."""
    return json.dumps(obj, ensure_ascii=True, separators=(",", ":"), allow_nan=False)


@dataclass
class CallContext:
    """What a service handler knows about its call."""

    hub: Hub
    service: str  # canonical name
    client: str | None  # connection id, or None when called from server-side code


@dataclass
class _Subscription:
    spelling: str  # the client's spelling of the topic name
    ids: set[str | None] = field(default_factory=set)


@dataclass
class _Topic:
    name: str
    type: str | None = None  # as first declared
    latch: bool = False
    hidden: bool = False  # left out of /rosapi/topics (per-session topics with a secret in their name)
    exclusive: bool = False  # only server-side code may publish (clients' publishes are refused)
    latched: JsonDict | None = None
    advertisers: set[str] = field(default_factory=set)
    subscribers: dict[str, _Subscription] = field(default_factory=dict)
    callbacks: list[Callable[[JsonDict], Any]] = field(default_factory=list)

    def idle(self) -> bool:
        return not (self.advertisers or self.subscribers or self.callbacks)


@dataclass
class _Service:
    name: str
    type: str | None
    provider: str  # SERVER or a connection id
    spelling: str  # the provider's spelling (used when forwarding calls)
    handler: ServiceHandler | None = None
    threaded: bool = False


class Connection:
    """One WebSocket client's state in the hub: its outgoing queue and what it owns."""

    def __init__(self, hub: Hub, cid: str, max_queue: int) -> None:
        self.hub = hub
        self.id = cid
        self.max_queue = max_queue
        self.hard_limit = 4 * max_queue
        # items: (text, key); key None = reply (never dropped), ("pub", t) droppable, ("latch", t) coalesced
        self.queue: deque[tuple[str, tuple[str, str] | None]] = deque()
        self.wakeup = asyncio.Event()
        self.closed = False
        self.dropped = 0
        self.advertised: set[str] = set()
        self.services: set[str] = set()
        self.tasks: set[asyncio.Task] = set()

    # -- outgoing queue (loop thread only) --------------------------------------------------------
    def push(self, text: str, key: tuple[str, str] | None = None) -> None:
        if self.closed:
            return
        q = self.queue
        if key is not None and key[0] == "latch":
            for i, (_, k) in enumerate(q):
                if k == key:
                    del q[i]
                    self.dropped += 1
                    break
        if len(q) >= self.max_queue:  # drop the oldest message of a non-latched topic
            for i, (_, k) in enumerate(q):
                if k is not None and k[0] == "pub":
                    del q[i]
                    self.dropped += 1
                    break
        if len(q) >= self.hard_limit:
            log.warning("client %s is not reading its replies; disconnecting it", self.id)
            self.closed = True
            q.clear()
        else:
            q.append((text, key))
        self.wakeup.set()

    async def next_message(self) -> str | None:
        """The next text to send, or ``None`` once the connection is closed."""
        while not self.queue:
            if self.closed:
                return None
            self.wakeup.clear()
            await self.wakeup.wait()
        return self.queue.popleft()[0]


class Hub:
    """Topics, services and params shared by every connection and every server-side app."""

    def __init__(self, *, max_queue: int = 256, max_message_bytes: int = 4 * 1024 * 1024) -> None:
        self.max_queue = max_queue
        self.max_message_bytes = max_message_bytes
        self.params: dict[str, Any] = {}
        self._topics: dict[str, _Topic] = {}
        self._services: dict[str, _Service] = {}
        self._conns: dict[str, Connection] = {}
        self._pending: dict[str, tuple[asyncio.Future, str]] = {}  # forwarded call id -> (future, provider)
        self._ids = itertools.count(1)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._loop_thread: int | None = None
        self._lock = threading.RLock()  # guards state changes made before a loop is attached

    # ================================================================ loop & threads
    def attach_loop(self, loop: asyncio.AbstractEventLoop | None = None) -> None:
        """Bind the hub to the event loop that runs the server (call from that loop)."""
        self._loop = loop or asyncio.get_running_loop()
        self._loop_thread = threading.get_ident()

    @property
    def loop(self) -> asyncio.AbstractEventLoop | None:
        return self._loop

    def _in_loop(self) -> bool:
        return self._loop is None or threading.get_ident() == self._loop_thread

    def call_soon(self, fn: Callable[..., Any], *args: Any) -> None:
        """Run ``fn(*args)`` on the hub's loop: now if already there, else thread-safely soon."""
        if self._in_loop():
            with self._lock:
                self._guarded(fn, *args)
        elif self._loop is not None and not self._loop.is_closed():
            self._loop.call_soon_threadsafe(self._guarded, fn, *args)

    @staticmethod
    def _guarded(fn: Callable[..., Any], *args: Any) -> None:
        try:
            fn(*args)
        except ProtocolError as e:
            log.error("server-side call: %s", e)

    # ================================================================ server-side API
    def advertise(self, topic: str, type_: str | None = None, *, latch: bool = False,
                  hidden: bool = False, exclusive: bool = False) -> None:
        """Declare a topic published by server-side code.

        ``hidden`` keeps it out of ``/rosapi/topics``; ``exclusive`` refuses (and logs) client publishes on it,
        so nobody can inject fake messages into, say, a state topic.
        """
        name = norm_name(topic)

        def add() -> None:
            self._advertise(SERVER, name, type_, latch)
            t = self._topics[name]
            t.hidden = t.hidden or hidden
            t.exclusive = t.exclusive or exclusive

        self.call_soon(add)

    def unadvertise(self, topic: str) -> None:
        self.call_soon(self._unadvertise, SERVER, norm_name(topic))

    def publish(self, topic: str, msg: JsonDict, *, latch: bool | None = None) -> None:
        """Send ``msg`` to every subscriber of ``topic``; thread-safe and non-blocking."""
        self.call_soon(self._publish, norm_name(topic), msg, latch, None)

    def subscribe(self, topic: str, callback: Callable[[JsonDict], Any], type_: str | None = None) -> None:
        """Call ``callback(msg)`` (on the loop) for every message published on ``topic``."""

        def add() -> None:
            t = self._topic(norm_name(topic), type_)
            t.callbacks.append(callback)

        self.call_soon(add)

    def advertise_service(
        self, name: str, type_: str | None, handler: ServiceHandler, *, threaded: bool = False
    ) -> None:
        """Serve ``name`` from Python; ``handler(args, ctx)`` may be sync or async."""
        canon = norm_name(name, "service")

        def add() -> None:
            self._services[canon] = _Service(canon, type_, SERVER, canon, handler, threaded)

        self.call_soon(add)

    def unadvertise_service(self, name: str) -> None:
        canon = norm_name(name, "service")
        self.call_soon(lambda: self._services.pop(canon, None))

    async def call(self, name: str, args: JsonDict | None = None, timeout: float | None = None) -> JsonDict:
        """Call any service (Python or client-provided) from server-side code; raises ServiceError."""
        ok, values = await self._call(norm_name(name, "service"), args or {}, timeout, None)
        if not ok:
            raise ServiceError(values)
        return values

    def topic_names(self) -> list[tuple[str, str]]:
        """``(name, type)`` of every live topic, sorted; the type is ``""`` when unknown."""
        return sorted((t.name, t.type or "") for t in self._topics.values() if not (t.idle() or t.hidden))

    def service_names(self) -> list[tuple[str, str]]:
        return sorted((s.name, s.type or "") for s in self._services.values())

    def topic_type(self, topic: str) -> str:
        t = self._topics.get(norm_name(topic))
        return (t.type or "") if t else ""

    def service_type(self, name: str) -> str:
        s = self._services.get(norm_name(name, "service"))
        return (s.type or "") if s else ""

    @property
    def connections(self) -> int:
        return len(self._conns)

    def stats(self) -> dict[str, Any]:
        """Connection count and, per connection, outgoing queue depth and messages dropped so far."""
        conns = list(self._conns.values())
        return {
            "connections": len(conns),
            "max_queue": self.max_queue,
            "queues": {c.id: {"depth": len(c.queue), "dropped": c.dropped} for c in conns},
            "topics": len(self._topics),
            "services": len(self._services),
        }

    # ================================================================ connections
    def connect(self) -> Connection:
        """A new WebSocket client (loop thread)."""
        conn = Connection(self, f"c{next(self._ids)}", self.max_queue)
        self._conns[conn.id] = conn
        log.debug("client %s connected", conn.id)
        return conn

    def disconnect(self, conn: Connection) -> None:
        """Forget everything ``conn`` owned: subscriptions, advertisements, services, pending calls."""
        if self._conns.pop(conn.id, None) is None:
            return
        conn.closed = True
        conn.wakeup.set()
        for t in list(self._topics.values()):
            t.subscribers.pop(conn.id, None)
            if conn.id in t.advertisers:
                self._unadvertise(conn.id, t.name)
            elif t.idle():
                self._topics.pop(t.name, None)
        for name in list(conn.services):
            svc = self._services.get(name)
            if svc is not None and svc.provider == conn.id:
                del self._services[name]
        for cid, (fut, provider) in list(self._pending.items()):
            if provider == conn.id:
                self._pending.pop(cid, None)
                if not fut.done():
                    fut.set_result((False, "service provider disconnected"))
        for task in conn.tasks:
            task.cancel()
        log.debug("client %s disconnected", conn.id)

    async def receive(self, conn: Connection, data: str | bytes) -> None:
        """Handle one frame from ``conn`` (text, or binary holding UTF-8 JSON). Never raises."""
        try:
            if len(data) > self.max_message_bytes:
                raise ProtocolError(f"message of {len(data)} bytes exceeds the {self.max_message_bytes} limit")
            if isinstance(data, bytes | bytearray | memoryview):
                try:
                    data = bytes(data).decode("utf-8")
                except UnicodeDecodeError as e:
                    raise ProtocolError(f"binary frame is not UTF-8 JSON: {e}") from None
            try:
                msg = json.loads(data, parse_constant=_reject_constant)
            except (json.JSONDecodeError, RecursionError) as e:
                raise ProtocolError(f"malformed JSON: {e}") from None
            if not isinstance(msg, dict):
                raise ProtocolError("message must be a JSON object")
            op = msg.get("op")
            handler = self._ops.get(op) if isinstance(op, str) else None
            if handler is None:
                raise ProtocolError(f"unknown op {op!r}")
            handler(self, conn, msg)
        except ProtocolError as e:
            log.error("client %s: %s", conn.id, e)
        except Exception:  # a bug must not take the connection down
            log.exception("client %s: internal error handling a message", conn.id)

    # ================================================================ ops
    @staticmethod
    def _id(msg: JsonDict) -> Any:
        mid = msg.get("id")
        return mid if isinstance(mid, str | int | float) and not isinstance(mid, bool) else None

    def _op_advertise(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        t = self._topics.get(name)
        if t is not None and t.exclusive:
            raise ProtocolError(f"advertise {name}: only the server publishes on this topic")
        self._advertise(conn.id, name, msg.get("type"), bool(msg.get("latch", False)))
        conn.advertised.add(name)

    def _op_unadvertise(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        self._unadvertise(conn.id, name)
        conn.advertised.discard(name)

    def _op_publish(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        body = msg.get("msg", {})
        if not isinstance(body, dict):
            raise ProtocolError(f"publish on {name}: msg must be an object")
        t = self._topics.get(name)
        if t is not None and t.exclusive:
            raise ProtocolError(f"publish on {name}: only the server publishes on this topic")
        latch = msg.get("latch")
        self._publish(name, body, None if latch is None else bool(latch), conn.id)

    def _op_subscribe(self, conn: Connection, msg: JsonDict) -> None:
        spelling = msg.get("topic")
        name = norm_name(spelling)
        t = self._topic(name, msg.get("type"))
        sub = t.subscribers.get(conn.id)
        if sub is None:
            sub = t.subscribers[conn.id] = _Subscription(spelling)
        sub.spelling = spelling
        sub.ids.add(self._id(msg))
        if t.latched is not None:
            conn.push(encode({"op": "publish", "topic": spelling, "msg": t.latched}), ("latch", name))

    def _op_unsubscribe(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        t = self._topics.get(name)
        sub = t.subscribers.get(conn.id) if t else None
        if sub is None:
            return
        sid = self._id(msg)
        if sid is None:
            sub.ids.clear()
        else:
            sub.ids.discard(sid)
        if not sub.ids:
            del t.subscribers[conn.id]
            if t.idle():
                self._topics.pop(name, None)

    def _op_call_service(self, conn: Connection, msg: JsonDict) -> None:
        spelling = msg.get("service")
        mid = self._id(msg)

        def reply(ok: bool, values: Any) -> None:
            out: JsonDict = {"op": "service_response", "service": spelling, "values": values, "result": ok}
            if mid is not None:
                out["id"] = mid
            conn.push(encode(out))

        try:
            name = norm_name(spelling, "service")
            args = msg.get("args", {})
            if args is None or args == []:
                args = {}
            if not isinstance(args, dict):
                raise ProtocolError("args must be an object")
            timeout = msg.get("timeout")
            if timeout is not None and (
                isinstance(timeout, bool) or not isinstance(timeout, int | float) or timeout <= 0
            ):
                raise ProtocolError(f"timeout must be a positive number of seconds, got {timeout!r}")
        except ProtocolError as e:
            log.error("client %s: call_service: %s", conn.id, e)
            reply(False, str(e))
            return

        async def run() -> None:
            ok, values = await self._call(name, args, timeout, conn.id)
            reply(ok, values)

        task = asyncio.get_running_loop().create_task(run())
        conn.tasks.add(task)
        task.add_done_callback(conn.tasks.discard)

    def _op_service_response(self, conn: Connection, msg: JsonDict) -> None:
        cid = msg.get("id")
        entry = self._pending.get(cid) if isinstance(cid, str) else None
        if entry is None or entry[1] != conn.id:
            raise ProtocolError(f"service_response with unknown id {cid!r}")
        fut, _ = self._pending.pop(cid)
        ok = msg.get("result", True) is not False
        values = msg.get("values", {})
        if ok and values is None:
            values = {}
        if ok and not isinstance(values, dict):
            ok, values = False, "provider returned non-object values"
        if not ok and not isinstance(values, str):
            values = json.dumps(values) if values is not None else "service call failed"
        if not fut.done():
            fut.set_result((ok, values))

    def _op_advertise_service(self, conn: Connection, msg: JsonDict) -> None:
        spelling = msg.get("service")
        name = norm_name(spelling, "service")
        old = self._services.get(name)
        if old is not None and old.provider == SERVER:
            raise ProtocolError(f"service {name} is provided by the server and cannot be replaced")
        if old is not None and old.provider != conn.id:
            log.warning("service %s: client %s replaces client %s", name, conn.id, old.provider)
            prev = self._conns.get(old.provider)
            if prev is not None:
                prev.services.discard(name)
        self._services[name] = _Service(name, msg.get("type"), conn.id, spelling)
        conn.services.add(name)

    def _op_unadvertise_service(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("service"), "service")
        svc = self._services.get(name)
        if svc is None or svc.provider != conn.id:
            raise ProtocolError(f"unadvertise_service {name}: not advertised by this client")
        del self._services[name]
        conn.services.discard(name)
        for cid, (fut, provider) in list(self._pending.items()):
            if provider == conn.id and not fut.done():
                self._pending.pop(cid, None)
                fut.set_result((False, "service was unadvertised"))

    def _op_ignored(self, conn: Connection, msg: JsonDict) -> None:
        log.debug("client %s: op %s accepted and ignored", conn.id, msg.get("op"))

    _ops: dict[str, Callable[[Hub, Connection, JsonDict], None]] = {
        "advertise": _op_advertise,
        "unadvertise": _op_unadvertise,
        "publish": _op_publish,
        "subscribe": _op_subscribe,
        "unsubscribe": _op_unsubscribe,
        "call_service": _op_call_service,
        "service_response": _op_service_response,
        "advertise_service": _op_advertise_service,
        "unadvertise_service": _op_unadvertise_service,
        "set_level": _op_ignored,
        "auth": _op_ignored,
    }

    # ================================================================ internals (loop thread)
    def _topic(self, name: str, type_: Any = None) -> _Topic:
        t = self._topics.get(name)
        if t is None:
            t = self._topics[name] = _Topic(name)
        if type_:
            if t.type is None:
                norm_type(type_)  # validates
                t.type = type_
            elif norm_type(type_) != norm_type(t.type):
                raise ProtocolError(f"topic {name} has type {t.type}, not {type_}")
        return t

    def _advertise(self, owner: str, name: str, type_: Any, latch: bool) -> None:
        t = self._topic(name, type_)
        t.advertisers.add(owner)
        t.latch = t.latch or latch

    def _unadvertise(self, owner: str, name: str) -> None:
        t = self._topics.get(name)
        if t is None:
            return
        t.advertisers.discard(owner)
        if not t.advertisers:
            t.latched = None
            t.latch = False
        if t.idle():
            self._topics.pop(name, None)

    def _publish(self, name: str, body: JsonDict, latch: bool | None, sender: str | None) -> None:
        t = self._topics.get(name)
        if t is None:
            t = self._topic(name)
        latched = t.latch if latch is None else latch
        try:  # refuse a message that cannot be sent before it is latched or fanned out
            first = encode({"op": "publish", "topic": name, "msg": body})
        except (TypeError, ValueError) as e:
            raise ProtocolError(f"publish on {name}: message is not JSON-serialisable ({e})") from None
        if latched:
            t.latched = body
        key = ("latch" if latched else "pub", name)
        cache: dict[str, str] = {name: first}
        try:
            for cid, sub in list(t.subscribers.items()):
                conn = self._conns.get(cid)
                if conn is None:
                    continue
                text = cache.get(sub.spelling)
                if text is None:
                    text = cache[sub.spelling] = encode({"op": "publish", "topic": sub.spelling, "msg": body})
                conn.push(text, key)
        except (TypeError, ValueError) as e:
            raise ProtocolError(f"publish on {name}: message is not JSON-serialisable ({e})") from None
        for cb in list(t.callbacks):
            try:
                res = cb(body)
                if inspect.isawaitable(res):
                    asyncio.ensure_future(res)
            except Exception:
                log.exception("subscriber callback on %s failed", name)

    async def _call(
        self, name: str, args: JsonDict, timeout: float | None, caller: str | None
    ) -> tuple[bool, Any]:
        svc = self._services.get(name)
        if svc is None:
            return False, f"unknown service {name}"
        try:
            coro = self._invoke(svc, args, caller)
            values = await (asyncio.wait_for(coro, timeout) if timeout else coro)
        except TimeoutError:
            return False, f"service {name} timed out after {timeout} s"
        except ServiceError as e:
            return False, str(e)
        except asyncio.CancelledError:
            raise
        except Exception as e:
            log.exception("service %s failed", name)
            return False, f"service {name} failed: {type(e).__name__}: {e}"
        return True, values

    async def _invoke(self, svc: _Service, args: JsonDict, caller: str | None) -> JsonDict:
        if svc.handler is None:  # forwarded to the client that advertised it
            provider = self._conns.get(svc.provider)
            if provider is None:
                raise ServiceError(f"service {svc.name} has no provider")
            cid = f"call:{svc.name}:{next(self._ids)}"
            fut: asyncio.Future = asyncio.get_running_loop().create_future()
            self._pending[cid] = (fut, provider.id)
            provider.push(encode({"op": "call_service", "id": cid, "service": svc.spelling, "args": args}))
            try:
                ok, values = await fut
            finally:
                self._pending.pop(cid, None)
            if not ok:
                raise ServiceError(values)
            return values
        ctx = CallContext(self, svc.name, caller)
        if svc.threaded:
            res = await asyncio.to_thread(svc.handler, args, ctx)
        else:
            res = svc.handler(args, ctx)
        if inspect.isawaitable(res):
            res = await res
        if res is None:
            res = {}
        if not isinstance(res, dict):
            raise TypeError(f"handler returned {type(res).__name__}, not a dict")
        encode(res)  # must be serialisable; raises here rather than in the reply
        return res
