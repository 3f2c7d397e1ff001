"""Services: the ones served in Python and the ones a client advertises, calls and their forwarding.

:class:`Services` holds the service table and the forwarded calls waiting for a client provider's answer. It
serves the server-side calls (``advertise_service``, ``call``) and the client ops ``call_service``,
``service_response``, ``advertise_service`` and ``unadvertise_service``.
"""

from __future__ import annotations

import asyncio
import inspect
import itertools
import json
import logging
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from mrsched.rosbridge.clients import Clients
from mrsched.rosbridge.connection import Connection
from mrsched.rosbridge.ops import msg_id, reply_options
from mrsched.rosbridge.wire import SERVER, JsonDict, ProtocolError, ServiceError, encode, norm_name, render

if TYPE_CHECKING:
    from mrsched.rosbridge.hub import Hub

log = logging.getLogger("mrsched.rosbridge.hub")


@dataclass
class CallContext:
    """What a service handler knows about its call."""

    hub: Hub
    service: str  # canonical name
    client: str | None  # connection id, or None when called from server-side code


ServiceHandler = Callable[[JsonDict, CallContext], JsonDict | None | Awaitable[JsonDict | None]]


@dataclass
class Service:
    name: str
    type: str | None
    provider: str  # SERVER or a connection id
    spelling: str  # the provider's spelling (used when forwarding calls)
    handler: ServiceHandler | None = None
    threaded: bool = False


def _reply(conn: Connection, spelling: Any, mid: Any, ok: bool, values: Any, compression: str = "none",
           fragment_size: int | None = None) -> None:
    out: JsonDict = {"op": "service_response", "service": spelling, "values": values, "result": ok}
    if mid is not None:
        out["id"] = mid
    conn.push(render(out, compression, fragment_size))


class Services:
    """Every service of the hub, and the calls forwarded to client providers."""

    def __init__(self, clients: Clients, hub: Hub) -> None:
        self.clients = clients
        self.hub = hub  # handed to handlers in their CallContext
        self._services: dict[str, Service] = {}
        self._pending: dict[str, tuple[asyncio.Future, str]] = {}  # forwarded call id -> (future, provider)
        self._ids = itertools.count(1)

    def ops(self) -> dict[str, Callable[[Connection, JsonDict], None]]:
        return {"call_service": self.op_call_service, "service_response": self.op_service_response,
                "advertise_service": self.op_advertise_service,
                "unadvertise_service": self.op_unadvertise_service}

    def __len__(self) -> int:
        return len(self._services)

    # ---------------------------------------------------------------- server side
    def add(self, name: str, type_: str | None, handler: ServiceHandler, threaded: bool) -> None:
        self._services[name] = Service(name, type_, SERVER, name, handler, threaded)

    def remove(self, name: str) -> None:
        self._services.pop(name, None)

    def names(self) -> list[tuple[str, str]]:
        return sorted((s.name, s.type or "") for s in self._services.values())

    def type_of(self, name: str) -> str:
        s = self._services.get(name)
        return (s.type or "") if s else ""

    def forget(self, conn: Connection) -> None:
        """A disconnecting client: its services go, calls waiting on it fail."""
        for name in list(conn.services):
            svc = self._services.get(name)
            if svc is not None and svc.provider == conn.id:
                del self._services[name]
        self._fail_pending(conn.id, "service provider disconnected")

    def _fail_pending(self, provider: str, why: str) -> None:
        for cid, (fut, prov) in list(self._pending.items()):
            if prov == provider:
                self._pending.pop(cid, None)
                if not fut.done():
                    fut.set_result((False, why))

    async def call(self, name: str, args: JsonDict, timeout: float | None, caller: str | None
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

    async def _invoke(self, svc: Service, args: JsonDict, caller: str | None) -> JsonDict:
        if svc.handler is None:  # forwarded to the client that advertised it
            provider = self.clients.get(svc.provider)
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
        ctx = CallContext(self.hub, svc.name, caller)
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

    # ---------------------------------------------------------------- client ops
    def refuse_call(self, conn: Connection, msg: JsonDict, why: str) -> None:
        """Answer a call that is not made (the rate limit) with ``result: false``."""
        _reply(conn, msg.get("service"), msg_id(msg), False, why)

    def op_call_service(self, conn: Connection, msg: JsonDict) -> None:
        spelling = msg.get("service")
        mid = msg_id(msg)
        compression, fragment_size = "none", None
        try:
            compression, fragment_size = reply_options(self.clients, conn, msg)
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
            self.clients.refuse(conn, "error", f"call_service: {e}", mid)
            _reply(conn, spelling, mid, False, str(e), compression, fragment_size)
            return

        async def run() -> None:
            ok, values = await self.call(name, args, timeout, conn.id)
            _reply(conn, spelling, mid, ok, values, compression, fragment_size)

        task = asyncio.get_running_loop().create_task(run())
        conn.tasks.add(task)
        task.add_done_callback(conn.tasks.discard)

    def op_service_response(self, conn: Connection, msg: JsonDict) -> None:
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

    def op_advertise_service(self, conn: Connection, msg: JsonDict) -> None:
        spelling = msg.get("service")
        name = norm_name(spelling, "service")
        old = self._services.get(name)
        if old is not None and old.provider == SERVER:
            raise ProtocolError(f"service {name} is provided by the server and cannot be replaced")
        if old is not None and old.provider != conn.id:
            log.warning("service %s: client %s replaces client %s", name, conn.id, old.provider)
            prev = self.clients.get(old.provider)
            if prev is not None:
                prev.services.discard(name)
        self._services[name] = Service(name, msg.get("type"), conn.id, spelling)
        conn.services.add(name)

    def op_unadvertise_service(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("service"), "service")
        svc = self._services.get(name)
        if svc is None or svc.provider != conn.id:
            raise ProtocolError(f"unadvertise_service {name}: not advertised by this client")
        del self._services[name]
        conn.services.discard(name)
        self._fail_pending(conn.id, "service was unadvertised")
