"""The hub as a library: bounded queues, latched coalescing, thread-safe publish, token guard."""

from __future__ import annotations

import asyncio
import json
import threading
import time

import pytest

from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import CallContext, Hub, ServiceError, norm_name, norm_type


def run(coro):
    return asyncio.run(coro)


def test_names_and_types():
    assert norm_name("chatter") == norm_name("/chatter") == norm_name("//chatter") == "/chatter"
    assert norm_type("std_msgs/msg/String") == norm_type("std_msgs/String") == "std_msgs/String"
    assert norm_type("rosapi/srv/Topics") == "rosapi/Topics"


def test_queue_drops_oldest_publishes_and_never_replies():
    async def main():
        hub = Hub(max_queue=5)
        hub.attach_loop()
        conn = hub.connect()
        await hub.receive(conn, json.dumps({"op": "subscribe", "topic": "/fast"}))
        for i in range(50):
            hub.publish("/fast", {"i": i})
        assert len(conn.queue) == 5 and conn.dropped == 45
        assert hub.stats()["queues"][conn.id] == {"depth": 5, "dropped": 45}
        assert [json.loads(t)["msg"]["i"] for t, _ in conn.queue] == [45, 46, 47, 48, 49]
        # replies are kept; publishes make way for them
        await hub.receive(conn, json.dumps({"op": "call_service", "id": "r", "service": "/none"}))
        await asyncio.sleep(0.01)
        kinds = [json.loads(t)["op"] for t, _ in conn.queue]
        assert kinds.count("service_response") == 1 and len(kinds) == 5
        return hub, conn

    run(main())


def test_client_piling_up_replies_is_disconnected():
    async def main():
        hub = Hub(max_queue=3)
        hub.attach_loop()
        conn = hub.connect()
        for i in range(20):  # hard limit: 4 × max_queue = 12 unsent replies
            await hub.receive(conn, json.dumps({"op": "call_service", "id": str(i), "service": "/none"}))
        await asyncio.sleep(0.05)
        assert conn.closed and not conn.queue
        assert await conn.next_message() is None

    run(main())


def test_overflow_drops_plain_publishes_before_latched_state():
    async def main():
        hub = Hub(max_queue=4)
        hub.attach_loop()
        hub.advertise("/state", "x/State", latch=True)
        conn = hub.connect()
        await hub.receive(conn, json.dumps({"op": "subscribe", "topic": "/state"}))
        await hub.receive(conn, json.dumps({"op": "subscribe", "topic": "/plain"}))
        hub.publish("/state", {"s": 1})
        for i in range(10):
            hub.publish("/plain", {"i": i})
        msgs = [json.loads(t) for t, _ in conn.queue]
        assert msgs[0]["msg"] == {"s": 1} and [m["msg"]["i"] for m in msgs[1:]] == [7, 8, 9]

    run(main())


def test_latched_topic_keeps_only_its_latest_copy_queued():
    async def main():
        hub = Hub(max_queue=100)
        hub.attach_loop()
        hub.advertise("/state", "x/State", latch=True)
        conn = hub.connect()
        await hub.receive(conn, json.dumps({"op": "subscribe", "topic": "state"}))
        for i in range(30):
            hub.publish("/state", {"i": i})
        msgs = [json.loads(t) for t, _ in conn.queue]
        assert msgs == [{"op": "publish", "topic": "state", "msg": {"i": 29}}]

    run(main())


def test_slow_client_cannot_grow_a_backlog(make_server):
    from servertools import RawClient

    srv = make_server(max_queue=20)
    slow, fast = RawClient(srv.url), RawClient(srv.url)
    try:
        slow.send({"op": "subscribe", "topic": "/flood"})
        fast.send({"op": "subscribe", "topic": "/flood"})
        fast.call("/rosapi/topics")
        payload = "y" * 20_000
        th = threading.Thread(target=lambda: [srv.hub.publish("/flood", {"i": i, "p": payload})
                                              for i in range(2000)])
        th.start()
        th.join(10)
        time.sleep(0.3)
        queues = srv.hub.stats()["queues"].values()
        assert all(q["depth"] <= 20 for q in queues)
        assert sum(q["dropped"] for q in queues) > 0
        # the reading client still gets the newest message (in its own time: the machine may be loaded)
        assert fast.expect(lambda m: m.get("op") == "publish" and m["msg"]["i"] == 1999, timeout=20)
        assert fast.call("/rosapi/get_time", cid="still")["result"]
    finally:
        slow.abort()
        fast.close()


def test_publish_from_threads_before_and_after_loop():
    hub = Hub()
    hub.advertise("/pre", "x/T", latch=True)
    hub.publish("/pre", {"v": 1})  # no loop yet: applied directly

    async def main():
        hub.attach_loop()
        conn = hub.connect()
        seen = []
        hub.subscribe("/from_client", seen.append)
        await hub.receive(conn, json.dumps({"op": "subscribe", "topic": "/pre"}))
        assert json.loads(conn.queue[0][0])["msg"] == {"v": 1}
        await hub.receive(conn, json.dumps({"op": "subscribe", "topic": "/t"}))
        threads = [threading.Thread(target=lambda k=k: [hub.publish("/t", {"k": k, "i": i}) for i in range(50)])
                   for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        await asyncio.sleep(0.1)  # the handed-over publishes run on the loop
        got = [json.loads(t)["msg"] for t, _ in list(conn.queue)[1:]]
        assert len(got) == 200
        for k in range(4):
            assert [m["i"] for m in got if m["k"] == k] == list(range(50))
        await hub.receive(conn, json.dumps({"op": "publish", "topic": "/from_client", "msg": {"z": 1}}))
        assert seen == [{"z": 1}]

    run(main())


def test_token_guard_wraps_sync_and_async_handlers():
    guard = TokenGuard("secret")

    @guard.require
    def write(args, ctx):
        return {"ok": True}

    @guard.require
    async def awrite(args, ctx):
        return {"ok": True}

    async def main():
        hub = Hub()
        hub.attach_loop()
        hub.advertise_service("/w", "x/W", write)
        hub.advertise_service("/aw", "x/W", awrite)
        for name in ("/w", "/aw"):
            assert await hub.call(name, {"token": "secret"}) == {"ok": True}
            with pytest.raises(ServiceError, match="token required"):
                await hub.call(name, {})
            with pytest.raises(ServiceError, match="invalid operator token"):
                await hub.call(name, {"token": "guess"})

    run(main())


def test_handlers_learn_who_called_them():
    """``ctx`` names the canonical service and the calling connection (``None`` for server-side calls)."""
    seen: list[CallContext] = []

    async def main():
        hub = Hub()
        hub.attach_loop()
        hub.advertise_service("who", "x/Who", lambda args, ctx: seen.append(ctx) or {"client": ctx.client})
        assert await hub.call("/who") == {"client": None}
        conn = hub.connect()
        await hub.receive(conn, json.dumps({"op": "call_service", "id": 1, "service": "who"}))
        await asyncio.sleep(0.01)
        reply = json.loads(conn.queue[0][0])
        assert reply["values"] == {"client": conn.id} and reply["service"] == "who"

    run(main())
    assert [c.service for c in seen] == ["/who", "/who"] and seen[0].hub is seen[1].hub


def test_unsendable_message_is_not_latched():
    """A publish that cannot be encoded (NaN) is refused before it replaces the latched message."""

    async def main():
        hub = Hub()
        hub.attach_loop()
        hub.advertise("/state", "std_msgs/String", latch=True)
        hub.publish("/state", {"data": "good"})
        await asyncio.sleep(0.01)
        try:
            hub.publish("/state", {"data": float("nan")})
        except Exception:
            pass  # the error is reported to the publisher; what matters is what stays latched
        await asyncio.sleep(0.01)
        conn = hub.connect()
        await hub.receive(conn, json.dumps({"op": "subscribe", "topic": "/state"}))
        await asyncio.sleep(0.01)
        msgs = [json.loads(t) for t, _ in conn.queue]
        assert [m["msg"] for m in msgs if m.get("op") == "publish"] == [{"data": "good"}]

    run(main())
