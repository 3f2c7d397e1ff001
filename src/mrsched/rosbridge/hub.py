"""The rosbridge core: an in-process hub of topics, services, actions and params that speaks rosbridge v2.

One :class:`Hub` serves every WebSocket connection of a ``mrsched serve`` process and every server-side
app plugged into it (the user study, the live supervisor). Apps use the Python API:

* ``hub.advertise(topic, type, latch=...)`` and ``hub.publish(topic, msg)`` — ``publish`` is thread-safe
  and never blocks: called from a thread other than the hub's event loop it is handed over with
  ``call_soon_threadsafe``.
* ``hub.subscribe(topic, callback)`` — ``callback(msg)`` runs on the loop for every message clients publish.
* ``hub.advertise_service(name, type, handler)`` — ``handler(args, ctx)`` returns (or, if async, resolves
  to) the response ``values`` dict; raising :class:`ServiceError` answers ``result: false`` with its text.
  ``threaded=True`` runs a blocking sync handler in a worker thread.
* ``hub.advertise_action(name, type, handler)`` — see :mod:`mrsched.rosbridge.actions`.

The parts: :mod:`~mrsched.rosbridge.wire` (names, JSON/CBOR, fragments), :mod:`~mrsched.rosbridge.connection`
(a client's bounded queue, throttling), :mod:`~mrsched.rosbridge.ops` and :mod:`~mrsched.rosbridge.actions`
(the client ops). This module holds the shared state and the server-side API. docs/rosbridge.md lists what
is supported, op by op.
"""

from __future__ import annotations

import asyncio
import inspect
import itertools
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mrsched.rosbridge.actions import ActionOps, _Action, _Goal
from mrsched.rosbridge.connection import Connection, Subscription
from mrsched.rosbridge.msgdefs import MessageDefinitions, packaged
from mrsched.rosbridge.ops import ServiceHandler, TopicServiceOps, _Service, msg_id
from mrsched.rosbridge.status import status_frame, wanted
from mrsched.rosbridge.wire import (
    SERVER,
    JsonDict,
    Payload,
    ProtocolError,
    RawEncoder,
    ServiceError,
    decode,
    encode,
    norm_name,
    norm_type,
    render,
)

__all__ = ["SERVER", "CallContext", "Connection", "Hub", "JsonDict", "ProtocolError", "ServiceError",
           "ServiceHandler", "encode", "norm_name", "norm_type"]

log = logging.getLogger(__name__)
# ops whose success a client at status level "info" hears of
INFO_OPS = frozenset(("advertise", "unadvertise", "subscribe", "unsubscribe", "advertise_service",
                      "unadvertise_service", "advertise_action", "unadvertise_action", "set_level"))



@dataclass
class CallContext:
    """What a service handler knows about its call."""

    hub: Hub
    service: str  # canonical name
    client: str | None  # connection id, or None when called from server-side code


@dataclass
class _Topic:
    name: str
    type: str | None = None  # as first declared
    latch: bool = False
    hidden: bool = False  # left out of /rosapi/topics (per-session topics with a secret in their name)
    exclusive: bool = False  # only server-side code may publish (clients' publishes are refused)
    typed: bool = False  # messages are conformed to the type's definition (listed by topics_and_raw_types)
    latched: JsonDict | None = None
    advertisers: set[str] = field(default_factory=set)
    subscribers: dict[str, Subscription] = field(default_factory=dict)
    callbacks: list[Callable[[JsonDict], Any]] = field(default_factory=list)

    def idle(self) -> bool:
        return not (self.advertisers or self.subscribers or self.callbacks)


class Hub(TopicServiceOps, ActionOps):
    """Topics, services, actions and params shared by every connection and every server-side app."""

    def __init__(self, *, max_queue: int = 256, max_message_bytes: int = 4 * 1024 * 1024,
                 definitions: MessageDefinitions | None = None) -> None:
        self.max_queue = max_queue
        self.max_message_bytes = max_message_bytes
        self.params: dict[str, Any] = {}
        self._definitions = definitions
        self.raw_encoder: RawEncoder | None = self._cdr  # (type, msg) -> CDR bytes, for "cbor-raw" subscribers
        self._topics: dict[str, _Topic] = {}
        self._services: dict[str, _Service] = {}
        self._actions: dict[str, _Action] = {}
        self._goals: dict[str, _Goal] = {}
        self._goal_tasks: set[asyncio.Task] = set()
        self._raw_warned: set[str] = set()  # topics already warned about for cbor-raw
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

    @property
    def definitions(self) -> MessageDefinitions:
        """The message definitions rosapi serves and typed topics follow (the packaged ones unless given)."""
        if self._definitions is None:
            self._definitions = packaged()
        return self._definitions

    def _cdr(self, type_: str, msg: JsonDict) -> bytes | None:
        if type_ not in self.definitions:
            return None
        try:
            return self.definitions.cdr(type_, msg)
        except ProtocolError as e:  # the message does not fit the definition (an untyped topic): plain CBOR
            log.debug("no CDR encoding: %s", e)
            return None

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
                  hidden: bool = False, exclusive: bool = False, typed: bool = False) -> None:
        """Declare a topic published by server-side code.

        ``hidden`` keeps it out of ``/rosapi/topics``; ``exclusive`` refuses (and logs) client publishes on it,
        so nobody can inject fake messages into, say, a state topic. ``typed`` promises that its messages follow
        the definition of ``type_`` (which must be known): each message is conformed to it (exactly its fields,
        defaults for what is left out; a message that does not fit is refused and logged), and the topic is
        listed by ``/rosapi/topics_and_raw_types``, so ROS tools such as Foxglove can decode it.
        """
        name = norm_name(topic)
        if typed and type_ not in self.definitions:
            raise ProtocolError(f"advertise {name}: no definition of type {type_!r} for a typed topic")

        def add() -> None:
            self._advertise(SERVER, name, type_, latch)
            t = self._topics[name]
            t.hidden = t.hidden or hidden
            t.exclusive = t.exclusive or exclusive
            t.typed = t.typed or typed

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

    def typed_topic_names(self) -> list[tuple[str, str]]:
        """``(name, type)`` of every live typed topic (its messages follow the type's definition), sorted."""
        return sorted((t.name, t.type or "") for t in self._topics.values()
                      if t.typed and not (t.idle() or t.hidden))

    def service_names(self) -> list[tuple[str, str]]:
        return sorted((s.name, s.type or "") for s in self._services.values())

    def subscribers(self, topic: str) -> int:
        """How many connections subscribe to ``topic`` now."""
        t = self._topics.get(norm_name(topic))
        return len(t.subscribers) if t else 0

    def advertisers(self, topic: str) -> int:
        """How many publishers (connections, and server-side code as one) advertise ``topic`` now."""
        t = self._topics.get(norm_name(topic))
        return len(t.advertisers) if t else 0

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
            "actions": len(self._actions),
        }

    # ================================================================ connections
    def connect(self) -> Connection:
        """A new WebSocket client (loop thread)."""
        conn = Connection(self, f"c{next(self._ids)}", self.max_queue)
        self._conns[conn.id] = conn
        log.debug("client %s connected", conn.id)
        return conn

    def disconnect(self, conn: Connection) -> None:
        """Forget everything ``conn`` owned: subscriptions, advertisements, services, actions, pending calls."""
        if self._conns.pop(conn.id, None) is None:
            return
        conn.closed = True
        conn.wakeup.set()
        for t in list(self._topics.values()):
            sub = t.subscribers.pop(conn.id, None)
            if sub is not None:
                sub.cancel()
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
        self._forget_actions_of(conn)
        for task in conn.tasks:
            task.cancel()
        log.debug("client %s disconnected", conn.id)

    async def receive(self, conn: Connection, data: str | bytes) -> None:
        """Handle one frame from ``conn`` (text, or binary holding UTF-8 JSON). Never raises."""
        msg: Any = None
        try:
            if len(data) > self.max_message_bytes:
                raise ProtocolError(f"message of {len(data)} bytes exceeds the {self.max_message_bytes} limit")
            if isinstance(data, bytes | bytearray | memoryview):
                try:
                    data = bytes(data).decode("utf-8")
                except UnicodeDecodeError as e:
                    raise ProtocolError(f"binary frame is not UTF-8 JSON: {e}") from None
            msg = decode(data)
            if not isinstance(msg, dict):
                raise ProtocolError("message must be a JSON object")
            self._dispatch(conn, msg)
        except ProtocolError as e:
            log.error("client %s: %s", conn.id, e)
            self.status(conn, "error", str(e), msg_id(msg) if isinstance(msg, dict) else None)
        except Exception:  # a bug must not take the connection down
            log.exception("client %s: internal error handling a message", conn.id)
            self.status(conn, "error", "internal error handling the message (logged by the server)")

    def _dispatch(self, conn: Connection, msg: JsonDict) -> None:
        op = msg.get("op")
        handler = self._ops.get(op) if isinstance(op, str) else None
        if handler is None:
            raise ProtocolError(f"unknown op {op!r}")
        handler(self, conn, msg)
        if op in INFO_OPS:
            what = msg.get("topic") or msg.get("service") or msg.get("action") or msg.get("level")
            self.status(conn, "info", f"{op} {what}: done", msg_id(msg))

    def status(self, conn: Connection, level: str, text: str, mid: Any = None) -> None:
        """Tell ``conn`` about its own op with a ``status`` message, if it asked for that level (set_level)."""
        if wanted(conn.status_level, level):
            conn.push(status_frame(level, text, mid), ("pub", "status"))  # droppable, as any non-latched message

    _ops: dict[str, Callable[[Hub, Connection, JsonDict], None]] = {
        "advertise": TopicServiceOps._op_advertise,
        "unadvertise": TopicServiceOps._op_unadvertise,
        "publish": TopicServiceOps._op_publish,
        "subscribe": TopicServiceOps._op_subscribe,
        "unsubscribe": TopicServiceOps._op_unsubscribe,
        "call_service": TopicServiceOps._op_call_service,
        "service_response": TopicServiceOps._op_service_response,
        "advertise_service": TopicServiceOps._op_advertise_service,
        "unadvertise_service": TopicServiceOps._op_unadvertise_service,
        "fragment": TopicServiceOps._op_fragment,
        "send_action_goal": ActionOps._op_send_action_goal,
        "cancel_action_goal": ActionOps._op_cancel_action_goal,
        "advertise_action": ActionOps._op_advertise_action,
        "unadvertise_action": ActionOps._op_unadvertise_action,
        "action_feedback": ActionOps._op_action_feedback,
        "action_result": ActionOps._op_action_result,
        "set_level": TopicServiceOps._op_set_level,
        "auth": TopicServiceOps._op_ignored,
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

    def _render_publish(self, t: _Topic, spelling: str, body: JsonDict, compression: str,
                        fragment_size: int | None, text: str | None = None) -> Payload:
        """One subscriber's payload of a ``publish``; ``cbor-raw`` carries the CDR bytes when they can be made."""
        obj: JsonDict = {"op": "publish", "topic": spelling, "msg": body}
        if compression == "cbor-raw":
            raw = self.raw_encoder(t.type or "", body) if (self.raw_encoder and t.type) else None
            if raw is None and t.name not in self._raw_warned:
                self._raw_warned.add(t.name)
                log.warning("topic %s: no CDR encoding for type %r; sending cbor instead of cbor-raw",
                            t.name, t.type)
            if raw is not None:
                secs, nsecs = divmod(time.time_ns(), 1_000_000_000)
                obj["msg"] = {"secs": secs, "nsecs": nsecs, "bytes": raw}
        return render(obj, compression, fragment_size, text)

    def _publish(self, name: str, body: JsonDict, latch: bool | None, sender: str | None) -> None:
        t = self._topics.get(name)
        if t is None:
            t = self._topic(name)
        latched = t.latch if latch is None else latch
        if t.typed and t.type:
            body = self.definitions.conform(t.type, body, f"publish on {name}")
        try:  # refuse a message that cannot be sent before it is latched or fanned out
            first = encode({"op": "publish", "topic": name, "msg": body})
        except (TypeError, ValueError) as e:
            raise ProtocolError(f"publish on {name}: message is not JSON-serialisable ({e})") from None
        if latched:
            t.latched = body
        key = ("latch" if latched else "pub", name)
        cache: dict[tuple[str, str, int | None], Payload] = {}
        try:
            for cid, sub in list(t.subscribers.items()):
                conn = self._conns.get(cid)
                if conn is None:
                    continue
                opts = sub.options()
                ck = (sub.spelling, opts.compression, opts.fragment_size)
                payload = cache.get(ck)
                if payload is None:
                    text = first if sub.spelling == name and opts.compression == "none" else None
                    payload = cache[ck] = self._render_publish(t, sub.spelling, body, opts.compression,
                                                               opts.fragment_size, text)
                conn.deliver(sub, payload, key)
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
