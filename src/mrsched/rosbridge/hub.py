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

The hub is composed of handler objects, each holding its own state: :class:`~mrsched.rosbridge.clients.Clients`
(the connections, admission, status messages), :class:`~mrsched.rosbridge.topics.Topics`,
:class:`~mrsched.rosbridge.services.Services`, :class:`~mrsched.rosbridge.actions.Actions`,
:class:`~mrsched.rosbridge.params.Params`, and per connection its queue
(:mod:`~mrsched.rosbridge.connection`) and incoming fragments (:mod:`~mrsched.rosbridge.fragments`). This
module reads frames, applies the per-client rate limits (:mod:`~mrsched.rosbridge.limits`), dispatches each op
to its handler and offers the server-side API. docs/rosbridge.md lists what is supported, op by op.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import threading
from collections.abc import Callable
from typing import Any

from mrsched.rosbridge.actions import ActionHandler, Actions
from mrsched.rosbridge.clients import Clients, Refused
from mrsched.rosbridge.connection import Connection, Subscription
from mrsched.rosbridge.limits import Limits
from mrsched.rosbridge.msgdefs import MessageDefinitions, packaged
from mrsched.rosbridge.ops import msg_id
from mrsched.rosbridge.params import Params
from mrsched.rosbridge.services import CallContext, ServiceHandler, Services
from mrsched.rosbridge.status import check_level
from mrsched.rosbridge.topics import Topics
from mrsched.rosbridge.wire import (
    SERVER,
    JsonDict,
    ProtocolError,
    RawEncoder,
    ServiceError,
    decode,
    encode,
    norm_name,
    norm_type,
)

__all__ = ["SERVER", "CallContext", "Connection", "Hub", "JsonDict", "Limits", "ProtocolError", "Refused",
           "ServiceError", "ServiceHandler", "Subscription", "encode", "norm_name", "norm_type"]

log = logging.getLogger(__name__)
# ops whose success a client at status level "info" hears of
INFO_OPS = frozenset(("advertise", "unadvertise", "subscribe", "unsubscribe", "advertise_service",
                      "unadvertise_service", "advertise_action", "unadvertise_action", "set_level"))
RATED_OPS = frozenset(("publish", "call_service", "send_action_goal"))
THREAD_DECODE_BYTES = 256 * 1024  # a larger frame is parsed in a worker thread (the loop stays free)


class Hub:
    """Topics, services, actions and params shared by every connection and every server-side app."""

    def __init__(self, *, max_queue: int | None = None, max_message_bytes: int | None = None,
                 definitions: MessageDefinitions | None = None, limits: Limits | None = None) -> None:
        lim = limits or Limits()
        given = {k: v for k, v in (("max_queue", max_queue), ("max_message_bytes", max_message_bytes))
                 if v is not None}
        self.limits = dataclasses.replace(lim, **given) if given else lim
        self._definitions = definitions
        self._loop: asyncio.AbstractEventLoop | None = None
        self._loop_thread: int | None = None
        self._lock = threading.RLock()  # guards state changes made before a loop is attached
        self.clients = Clients(self.limits, lambda: self._loop)
        self.topics = Topics(self.clients, lambda: self.definitions)
        self.services = Services(self.clients, self)
        self.actions = Actions(self.clients, self.call_soon)
        self.params = Params(self.limits)
        self._ops: dict[str, Callable[[Connection, JsonDict], None]] = {
            **self.topics.ops(), **self.services.ops(), **self.actions.ops(),
            "set_level": self._op_set_level, "auth": self._op_ignored,
        }

    @property
    def max_queue(self) -> int:
        return self.limits.max_queue

    @property
    def max_message_bytes(self) -> int:
        return self.limits.max_message_bytes

    @property
    def raw_encoder(self) -> RawEncoder | None:
        """(type, msg) -> CDR bytes, for ``cbor-raw`` subscribers (None: they get plain CBOR)."""
        return self.topics.raw_encoder

    @raw_encoder.setter
    def raw_encoder(self, encoder: RawEncoder | None) -> None:
        self.topics.raw_encoder = encoder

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
        self.call_soon(lambda: self.topics.declare(name, type_, latch=latch, hidden=hidden, exclusive=exclusive,
                                                   typed=typed))

    def unadvertise(self, topic: str) -> None:
        self.call_soon(self.topics.remove_advertiser, SERVER, norm_name(topic))

    def publish(self, topic: str, msg: JsonDict, *, latch: bool | None = None) -> None:
        """Send ``msg`` to every subscriber of ``topic``; thread-safe and non-blocking."""
        self.call_soon(self.topics.publish, norm_name(topic), msg, latch)

    def subscribe(self, topic: str, callback: Callable[[JsonDict], Any], type_: str | None = None) -> None:
        """Call ``callback(msg)`` (on the loop) for every message published on ``topic``."""
        self.call_soon(self.topics.add_callback, norm_name(topic), callback, type_)

    def advertise_service(
        self, name: str, type_: str | None, handler: ServiceHandler, *, threaded: bool = False
    ) -> None:
        """Serve ``name`` from Python; ``handler(args, ctx)`` may be sync or async."""
        self.call_soon(self.services.add, norm_name(name, "service"), type_, handler, threaded)

    def unadvertise_service(self, name: str) -> None:
        self.call_soon(self.services.remove, norm_name(name, "service"))

    async def call(self, name: str, args: JsonDict | None = None, timeout: float | None = None) -> JsonDict:
        """Call any service (Python or client-provided) from server-side code; raises ServiceError."""
        ok, values = await self.services.call(norm_name(name, "service"), args or {}, timeout, None)
        if not ok:
            raise ServiceError(values)
        return values

    def advertise_action(self, name: str, type_: str | None, handler: ActionHandler) -> None:
        """Serve the action ``name`` from Python; ``handler(args, goal)`` runs in a worker thread per goal."""
        self.call_soon(self.actions.add, norm_name(name, "action"), type_, handler)

    def unadvertise_action(self, name: str) -> None:
        self.call_soon(self.actions.drop, norm_name(name, "action"), "action was unadvertised")

    def cancel_all_goals(self) -> int:
        """Ask every running server-side goal to stop (the server is shutting down); how many were asked."""
        return self.actions.cancel_all_goals()

    def allow_origin(self, origin: str) -> None:
        """Let browser pages of ``origin`` (``scheme://host[:port]``) connect; ValueError if it is not one."""
        self.clients.origins.allow(origin)

    def topic_names(self) -> list[tuple[str, str]]:
        """``(name, type)`` of every live topic, sorted; the type is ``""`` when unknown."""
        return self.topics.names()

    def typed_topic_names(self) -> list[tuple[str, str]]:
        """``(name, type)`` of every live typed topic (its messages follow the type's definition), sorted."""
        return self.topics.names(typed_only=True)

    def service_names(self) -> list[tuple[str, str]]:
        return self.services.names()

    def action_names(self) -> list[tuple[str, str]]:
        """``(name, type)`` of every action served, sorted."""
        return self.actions.names()

    def subscribers(self, topic: str) -> int:
        """How many connections subscribe to ``topic`` now."""
        t = self.topics.get(norm_name(topic))
        return len(t.subscribers) if t else 0

    def advertisers(self, topic: str) -> int:
        """How many publishers (connections, and server-side code as one) advertise ``topic`` now."""
        t = self.topics.get(norm_name(topic))
        return len(t.advertisers) if t else 0

    def topic_type(self, topic: str) -> str:
        t = self.topics.get(norm_name(topic))
        return (t.type or "") if t else ""

    def service_type(self, name: str) -> str:
        return self.services.type_of(norm_name(name, "service"))

    @property
    def connections(self) -> int:
        return len(self.clients)

    def stats(self) -> dict[str, Any]:
        """Connection count and, per connection, outgoing queue depth (payloads, bytes, frames) and drops."""
        conns = list(self.clients)
        return {
            "connections": len(conns),
            "max_queue": self.limits.max_queue,
            "queues": {c.id: {"depth": len(c.queue), "dropped": c.dropped} for c in conns},
            "queued_bytes": sum(c.queued_bytes for c in conns),
            "queued_frames": sum(c.queued_frames for c in conns),
            "topics": len(self.topics),
            "services": len(self.services),
            "actions": len(self.actions),
        }

    # ================================================================ connections
    def connect(self, origin: str | None = None, host: str | None = None) -> Connection:
        """A new WebSocket client (loop thread); :class:`Refused` over the connection cap or from a page
        whose ``Origin`` is not allowed (``host``: the ``Host`` header, for the server's own origin)."""
        return self.clients.connect(origin, host)

    def disconnect(self, conn: Connection) -> None:
        """Forget everything ``conn`` owned: subscriptions, advertisements, services, actions, pending calls."""
        if not self.clients.remove(conn):
            return
        self.topics.forget(conn)
        self.services.forget(conn)
        self.actions.forget(conn)
        for task in conn.tasks:
            task.cancel()
        log.debug("client %s disconnected", conn.id)

    async def _decode(self, text: str) -> Any:
        if len(text) > THREAD_DECODE_BYTES and self._loop is not None:
            return await asyncio.to_thread(decode, text)
        return decode(text)

    async def receive(self, conn: Connection, data: str | bytes) -> None:
        """Handle one frame from ``conn`` (text, or binary holding UTF-8 JSON). Never raises.

        A frame the hub cannot read at all (too large, not UTF-8, malformed JSON, not a JSON object) is
        answered with one ``error`` status even if the client never sent ``set_level`` (as rosbridge_suite
        does), unless it set its level to ``none``; what is wrong with a readable op is heard per the level.
        """
        msg: Any = None
        readable = False
        try:
            if len(data) > self.limits.max_message_bytes:
                raise ProtocolError(f"message of {len(data)} bytes exceeds the {self.limits.max_message_bytes}"
                                    " limit")
            if isinstance(data, bytes | bytearray | memoryview):
                try:
                    data = bytes(data).decode("utf-8")
                except UnicodeDecodeError as e:
                    raise ProtocolError(f"binary frame is not UTF-8 JSON: {e}") from None
            msg = await self._decode(data)
            if not isinstance(msg, dict):
                raise ProtocolError("message must be a JSON object")
            readable = True
            if msg.get("op") == "fragment":
                msg = await self._reassemble(conn, msg)
                if msg is None:
                    return
            if not isinstance(msg.get("op"), str) or msg["op"] not in self._ops:
                raise ProtocolError(f"unknown op {msg.get('op')!r}")
            self._dispatch(conn, msg)
        except ProtocolError as e:
            self.clients.refuse(conn, "error", str(e), msg_id(msg) if isinstance(msg, dict) else None,
                                unsolicited=not readable)
        except Exception:  # a bug must not take the connection down
            log.exception("client %s: internal error handling a message", conn.id)
            self.clients.status(conn, "error", "internal error handling the message (logged by the server)")

    async def _reassemble(self, conn: Connection, piece: JsonDict) -> JsonDict | None:
        """One ``fragment`` op; the whole message once its last piece is in."""
        text, dropped = conn.fragments.add(piece)
        for fid in dropped:
            self.clients.refuse(conn, "warning", f"incomplete fragments {fid} dropped (too old, or too many "
                                "incomplete messages)", log_level=logging.WARNING)
        if text is None:
            return None
        whole = await self._decode(text)
        if not isinstance(whole, dict) or whole.get("op") == "fragment":
            raise ProtocolError("fragments did not form a rosbridge message")
        return whole

    def _dispatch(self, conn: Connection, msg: JsonDict) -> None:
        op = msg["op"]
        if op in RATED_OPS:
            bucket = conn.publish_bucket if op == "publish" else conn.call_bucket
            if not bucket.take():
                self._over_rate(conn, op, msg, bucket.rate)
                return
        self._ops[op](conn, msg)
        if op in INFO_OPS:
            what = msg.get("topic") or msg.get("service") or msg.get("action") or msg.get("level")
            self.clients.status(conn, "info", f"{op} {what}: done", msg_id(msg))

    def _over_rate(self, conn: Connection, op: str, msg: JsonDict, rate: float) -> None:
        """An op over the client's rate: dropped (a call answered with ``result: false``), with a warning."""
        text = f"{op}: over this client's limit of {rate:g} per second; dropped"
        self.clients.refuse(conn, "warning", text, msg_id(msg), unsolicited=True, log_level=logging.WARNING)
        try:
            if op == "call_service":
                self.services.refuse_call(conn, msg, text)
            elif op == "send_action_goal":
                self.actions.refuse_goal(conn, msg, text)
        except ProtocolError:  # no usable name to answer under: dropping it is all there is
            pass

    def status(self, conn: Connection, level: str, text: str, mid: Any = None) -> None:
        """Tell ``conn`` about its own op with a ``status`` message, if it asked for that level (set_level)."""
        self.clients.status(conn, level, text, mid)

    def _op_ignored(self, conn: Connection, msg: JsonDict) -> None:
        log.debug("client %s: op %s accepted and ignored", conn.id, msg.get("op"))
        self.clients.status(conn, "info", f"{msg.get('op')}: accepted and ignored (the operator token is per "
                            "call)", msg_id(msg))

    def _op_set_level(self, conn: Connection, msg: JsonDict) -> None:
        """The status level this client hears from now on (a bad level: the op is dropped, as the protocol says)."""
        conn.status_level = check_level(msg.get("level"))
        conn.level_set = True
