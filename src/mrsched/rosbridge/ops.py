"""The hub's handlers of the client ops for topics, services and fragments (rosbridge v2).

A mixin of :class:`~mrsched.rosbridge.hub.Hub`: each ``_op_<name>(conn, msg)`` acts on one decoded client
message and raises :class:`ProtocolError` for anything it cannot act on (the hub logs it; the connection
stays open). Action ops live in :mod:`mrsched.rosbridge.actions`.
"""

from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from mrsched.rosbridge.connection import Connection, SubOptions, Subscription
from mrsched.rosbridge.status import check_level
from mrsched.rosbridge.wire import (
    SERVER,
    JsonDict,
    ProtocolError,
    check_compression,
    check_fragment_size,
    decode,
    norm_name,
    render,
)

if TYPE_CHECKING:
    from mrsched.rosbridge.hub import CallContext, Hub

log = logging.getLogger("mrsched.rosbridge.hub")

ServiceHandler = Callable[[JsonDict, "CallContext"], JsonDict | None | Awaitable[JsonDict | None]]


@dataclass
class _Service:
    name: str
    type: str | None
    provider: str  # SERVER or a connection id
    spelling: str  # the provider's spelling (used when forwarding calls)
    handler: ServiceHandler | None = None
    threaded: bool = False


def msg_id(msg: JsonDict) -> Any:
    """The message's ``id`` if it is a usable one (``null``, booleans and objects count as no id)."""
    mid = msg.get("id")
    return mid if isinstance(mid, str | int | float) and not isinstance(mid, bool) else None


def _number(msg: JsonDict, field: str, integer: bool = False) -> float:
    v = msg.get(field)
    if v is None:
        return 0
    if isinstance(v, bool) or not isinstance(v, int | float) or v < 0 or (integer and v != int(v)):
        kind = "a non-negative integer" if integer else "a non-negative number"
        raise ProtocolError(f"{field} must be {kind}, got {v!r}")
    return int(v) if integer else float(v)


def reply_options(msg: JsonDict) -> tuple[str, int | None]:
    """``compression`` and ``fragment_size`` a caller asked for its replies (call_service, send_action_goal)."""
    return check_compression(msg.get("compression")), check_fragment_size(msg.get("fragment_size"))


class TopicServiceOps:
    """Client ops on topics and services; mixed into the hub."""

    def _op_advertise(self: Hub, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        t = self._topics.get(name)
        if t is not None and t.exclusive:
            raise ProtocolError(f"advertise {name}: only the server publishes on this topic")
        type_ = msg.get("type")
        self._advertise(conn.id, name, type_, bool(msg.get("latch", False)))
        t = self._topics[name]
        if type_ and type_ in self.definitions and SERVER not in t.advertisers:
            t.typed = True  # as rosbridge_suite fills a ROS message from the JSON (server topics opt in)
        conn.advertised.add(name)

    def _op_unadvertise(self: Hub, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        if name not in conn.advertised:
            self.status(conn, "warning", f"unadvertise {name}: this client does not advertise it", msg_id(msg))
        self._unadvertise(conn.id, name)
        conn.advertised.discard(name)

    def _op_publish(self: Hub, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        body = msg.get("msg", {})
        if not isinstance(body, dict):
            raise ProtocolError(f"publish on {name}: msg must be an object")
        t = self._topics.get(name)
        if t is not None and t.exclusive:
            raise ProtocolError(f"publish on {name}: only the server publishes on this topic")
        latch = msg.get("latch")
        d = self.definitions.get(t.type) if t is not None and t.typed else None
        self._publish(name, body, None if latch is None else bool(latch), conn.id)
        missing = [f.name for f in d.fields if body.get(f.name) is None] if d is not None else []
        if missing:
            self.status(conn, "warning", f"publish on {name}: no {', '.join(missing)}; the defaults were used",
                        msg_id(msg))

    def _op_subscribe(self: Hub, conn: Connection, msg: JsonDict) -> None:
        spelling = msg.get("topic")
        name = norm_name(spelling)
        opts = SubOptions(throttle_ms=_number(msg, "throttle_rate"),
                          queue_length=int(_number(msg, "queue_length", integer=True)),
                          fragment_size=check_fragment_size(msg.get("fragment_size")),
                          compression=check_compression(msg.get("compression")))
        t = self._topic(name, msg.get("type"))
        sub = t.subscribers.get(conn.id)
        if sub is None:
            sub = t.subscribers[conn.id] = Subscription(spelling)
        sub.spelling = spelling
        sub.ids[msg_id(msg)] = opts
        sub.latest = opts.compression
        if opts.compression == "cbor-raw" and (not t.type or t.type not in self.definitions):
            self.status(conn, "warning", f"subscribe {name}: no definition of type {t.type!r}, so its messages "
                        "come as cbor, not cbor-raw", msg_id(msg))
        if t.latched is not None:
            eff = sub.options()
            payload = self._render_publish(t, spelling, t.latched, eff.compression, eff.fragment_size)
            conn.push(payload, ("latch", name))

    def _op_unsubscribe(self: Hub, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("topic"))
        t = self._topics.get(name)
        sub = t.subscribers.get(conn.id) if t else None
        if sub is None:
            self.status(conn, "warning", f"unsubscribe {name}: this client is not subscribed to it", msg_id(msg))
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

    def _op_call_service(self: Hub, conn: Connection, msg: JsonDict) -> None:
        spelling = msg.get("service")
        mid = msg_id(msg)
        compression, fragment_size = "none", None

        def reply(ok: bool, values: Any) -> None:
            out: JsonDict = {"op": "service_response", "service": spelling, "values": values, "result": ok}
            if mid is not None:
                out["id"] = mid
            conn.push(render(out, compression, fragment_size))

        try:
            compression, fragment_size = reply_options(msg)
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
            self.status(conn, "error", f"call_service: {e}", mid)
            reply(False, str(e))
            return

        async def run() -> None:
            ok, values = await self._call(name, args, timeout, conn.id)
            reply(ok, values)

        task = asyncio.get_running_loop().create_task(run())
        conn.tasks.add(task)
        task.add_done_callback(conn.tasks.discard)

    def _op_service_response(self: Hub, conn: Connection, msg: JsonDict) -> None:
        """A client-provided service answers a forwarded call.

        As in rosbridge_suite, an object in ``values`` *is* the response, whatever ``result`` says (roslibpy
        sends ``result: false`` when its handler returns a falsy value, and callers still get the values).
        Only ``result: false`` with a non-object ``values`` (an error text) makes the call fail.
        """
        cid = msg.get("id")
        entry = self._pending.get(cid) if isinstance(cid, str) else None
        if entry is None or entry[1] != conn.id:
            raise ProtocolError(f"service_response with unknown id {cid!r}")
        fut, _ = self._pending.pop(cid)
        values = msg.get("values")
        if values is None or isinstance(values, dict):
            ok, values = True, values or {}
        elif msg.get("result", True) is False:
            ok = False
            values = values if isinstance(values, str) else json.dumps(values)
        else:
            ok, values = False, "provider returned non-object values"
        if not fut.done():
            fut.set_result((ok, values))

    def _op_advertise_service(self: Hub, conn: Connection, msg: JsonDict) -> None:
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

    def _op_unadvertise_service(self: Hub, conn: Connection, msg: JsonDict) -> None:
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

    def _op_fragment(self: Hub, conn: Connection, msg: JsonDict) -> None:
        """One piece of a client message too large for one frame; the whole is handled once complete."""
        text = conn.add_fragment(msg, self.max_message_bytes)
        if text is None:
            return
        whole = decode(text)
        if not isinstance(whole, dict) or whole.get("op") == "fragment":
            raise ProtocolError("fragments did not form a rosbridge message")
        self._dispatch(conn, whole)

    def _op_ignored(self: Hub, conn: Connection, msg: JsonDict) -> None:
        log.debug("client %s: op %s accepted and ignored", conn.id, msg.get("op"))
        self.status(conn, "info", f"{msg.get('op')}: accepted and ignored (the operator token is per call)",
                    msg_id(msg))

    def _op_set_level(self: Hub, conn: Connection, msg: JsonDict) -> None:
        """The status level this client hears from now on (a bad level: the op is dropped, as the protocol says)."""
        conn.status_level = check_level(msg.get("level"))
