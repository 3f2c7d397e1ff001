"""Topics: who advertises and subscribes what, latched messages, and the fan-out of one publish.

:class:`Topics` holds every topic's state and serves both the server-side calls (``advertise``, ``publish``,
``subscribe`` with a Python callback) and the client ops ``advertise``, ``unadvertise``, ``publish``,
``subscribe`` and ``unsubscribe``. Each op raises :class:`ProtocolError` for anything it cannot act on (the
hub reports it; the connection stays open). Names are canonical (:func:`~mrsched.rosbridge.wire.norm_name`);
clients get their own spelling back.
"""

from __future__ import annotations

import asyncio
import inspect
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mrsched.rosbridge.clients import Clients
from mrsched.rosbridge.connection import Connection, SubOptions, Subscription
from mrsched.rosbridge.msgdefs import MessageDefinitions
from mrsched.rosbridge.ops import msg_id, number, sub_fragment_size
from mrsched.rosbridge.wire import (
    SERVER,
    JsonDict,
    Payload,
    ProtocolError,
    RawEncoder,
    check_compression,
    encode,
    norm_name,
    norm_type,
    render,
)

log = logging.getLogger("mrsched.rosbridge.hub")

ROSOUT = "/rosout"  # the server's log topic (rosapi lists it); clients may not advertise or publish on it


@dataclass
class Topic:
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


class Topics:
    """Every topic of the hub, and the ops on them."""

    def __init__(self, clients: Clients, definitions: Callable[[], MessageDefinitions]) -> None:
        self.clients = clients
        self._definitions = definitions
        self._topics: dict[str, Topic] = {}
        self._raw_warned: set[str] = set()  # topics already warned about for cbor-raw
        self.raw_encoder: RawEncoder | None = self._cdr  # (type, msg) -> CDR bytes, for "cbor-raw" subscribers

    @property
    def definitions(self) -> MessageDefinitions:
        return self._definitions()

    def ops(self) -> dict[str, Callable[[Connection, JsonDict], None]]:
        return {"advertise": self.op_advertise, "unadvertise": self.op_unadvertise, "publish": self.op_publish,
                "subscribe": self.op_subscribe, "unsubscribe": self.op_unsubscribe}

    def __len__(self) -> int:
        return len(self._topics)

    def get(self, name: str) -> Topic | None:
        return self._topics.get(name)

    def _cdr(self, type_: str, msg: JsonDict) -> bytes | None:
        if type_ not in self.definitions:
            return None
        try:
            return self.definitions.cdr(type_, msg)
        except ProtocolError as e:  # the message does not fit the definition (an untyped topic): plain CBOR
            log.debug("no CDR encoding: %s", e)
            return None

    # ---------------------------------------------------------------- server side (loop thread)
    def declare(self, name: str, type_: str | None, *, latch: bool, hidden: bool, exclusive: bool,
                typed: bool) -> None:
        self.add_advertiser(SERVER, name, type_, latch)
        t = self._topics[name]
        t.hidden = t.hidden or hidden
        t.exclusive = t.exclusive or exclusive
        t.typed = t.typed or typed

    def add_callback(self, name: str, callback: Callable[[JsonDict], Any], type_: str | None) -> None:
        self.topic(name, type_).callbacks.append(callback)

    def names(self, typed_only: bool = False) -> list[tuple[str, str]]:
        return sorted((t.name, t.type or "") for t in self._topics.values()
                      if not (t.idle() or t.hidden) and (t.typed or not typed_only))

    # ---------------------------------------------------------------- state
    def topic(self, name: str, type_: Any = None) -> Topic:
        t = self._topics.get(name)
        if t is None:
            t = self._topics[name] = Topic(name)
        if type_:
            if t.type is None:
                norm_type(type_)  # validates
                t.type = type_
            elif norm_type(type_) != norm_type(t.type):
                raise ProtocolError(f"topic {name} has type {t.type}, not {type_}")
        return t

    def add_advertiser(self, owner: str, name: str, type_: Any, latch: bool) -> None:
        t = self.topic(name, type_)
        t.advertisers.add(owner)
        t.latch = t.latch or latch

    def remove_advertiser(self, owner: str, name: str) -> None:
        t = self._topics.get(name)
        if t is None:
            return
        t.advertisers.discard(owner)
        if not t.advertisers:
            t.latched = None
            t.latch = False
        if t.idle():
            self._topics.pop(name, None)

    def forget(self, conn: Connection) -> None:
        """A disconnecting client: its subscriptions and advertisements go."""
        for t in list(self._topics.values()):
            sub = t.subscribers.pop(conn.id, None)
            if sub is not None:
                sub.cancel()
            if conn.id in t.advertisers:
                self.remove_advertiser(conn.id, t.name)
            elif t.idle():
                self._topics.pop(t.name, None)

    # ---------------------------------------------------------------- fan-out
    def render_publish(self, t: Topic, spelling: str, body: JsonDict, compression: str,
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

    def publish(self, name: str, body: JsonDict, latch: bool | None) -> None:
        t = self._topics.get(name)
        if t is None:
            t = self.topic(name)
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
                conn = self.clients.get(cid)
                if conn is None:
                    continue
                opts = sub.options()
                ck = (sub.spelling, opts.compression, opts.fragment_size)
                payload = cache.get(ck)
                if payload is None:
                    text = first if sub.spelling == name and opts.compression == "none" else None
                    payload = cache[ck] = self.render_publish(t, sub.spelling, body, opts.compression,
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

    # ---------------------------------------------------------------- client ops
    def op_advertise(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        t = self._topics.get(name)
        if name == ROSOUT or (t is not None and t.exclusive):
            raise ProtocolError(f"advertise {name}: only the server publishes on this topic")
        type_ = msg.get("type")
        self.add_advertiser(conn.id, name, type_, bool(msg.get("latch", False)))
        t = self._topics[name]
        if type_ and type_ in self.definitions and SERVER not in t.advertisers:
            t.typed = True  # as rosbridge_suite fills a ROS message from the JSON (server topics opt in)
        conn.advertised.add(name)

    def op_unadvertise(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        if name not in conn.advertised:
            self.clients.status(conn, "warning", f"unadvertise {name}: this client does not advertise it",
                                msg_id(msg))
        self.remove_advertiser(conn.id, name)
        conn.advertised.discard(name)

    def op_publish(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        body = msg.get("msg", {})
        if not isinstance(body, dict):
            raise ProtocolError(f"publish on {name}: msg must be an object")
        t = self._topics.get(name)
        if name == ROSOUT or (t is not None and t.exclusive):
            raise ProtocolError(f"publish on {name}: only the server publishes on this topic")
        latch = msg.get("latch")
        d = self.definitions.get(t.type) if t is not None and t.typed else None
        self.publish(name, body, None if latch is None else bool(latch))
        missing = [f.name for f in d.fields if body.get(f.name) is None] if d is not None else []
        if missing:
            self.clients.status(conn, "warning", f"publish on {name}: no {', '.join(missing)}; the defaults "
                                "were used", msg_id(msg))

    def op_subscribe(self, conn: Connection, msg: JsonDict) -> None:
        spelling = msg.get("topic")
        name = norm_name(spelling)
        opts = SubOptions(throttle_ms=number(msg, "throttle_rate"),
                          queue_length=int(number(msg, "queue_length", integer=True)),
                          fragment_size=sub_fragment_size(self.clients, conn, msg),
                          compression=check_compression(msg.get("compression")))
        t = self.topic(name, msg.get("type"))
        sub = t.subscribers.get(conn.id)
        if sub is None:
            sub = t.subscribers[conn.id] = Subscription(spelling)
        sub.spelling = spelling
        sub.ids[msg_id(msg)] = opts
        sub.latest = opts.compression
        if opts.compression == "cbor-raw" and (not t.type or t.type not in self.definitions):
            self.clients.status(conn, "warning", f"subscribe {name}: no definition of type {t.type!r}, so its "
                                "messages come as cbor, not cbor-raw", msg_id(msg))
        if t.latched is not None:
            eff = sub.options()
            payload = self.render_publish(t, spelling, t.latched, eff.compression, eff.fragment_size)
            conn.push(payload, ("latch", name))

    def op_unsubscribe(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        t = self._topics.get(name)
        sub = t.subscribers.get(conn.id) if t else None
        if t is None or sub is None:
            self.clients.status(conn, "warning", f"unsubscribe {name}: this client is not subscribed to it",
                                msg_id(msg))
            return
        sid = msg_id(msg)
        if sid is None:
            sub.ids.clear()
        else:
            sub.ids.pop(sid, None)
        if not sub.ids:
            sub.cancel()
            del t.subscribers[conn.id]
            if t.idle():
                self._topics.pop(name, None)
