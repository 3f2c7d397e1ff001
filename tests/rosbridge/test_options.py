"""Subscription and reply options of rosbridge v2: throttle_rate, queue_length, fragment_size (and incoming
fragment ops), compression cbor."""

from __future__ import annotations

import asyncio
import json
import threading
import time

import cbor2
import pytest

from mrsched.rosbridge.hub import Hub


def _frames(c, timeout: float = 1.0) -> list:
    """Raw frames (text or bytes) until ``timeout`` passes without one."""
    out = []
    try:
        while True:
            out.append(c.ws.recv(timeout=timeout))
    except TimeoutError:
        return out


def _publish_from_thread(hub: Hub, topic: str, n: int, every_s: float, payload: str = "") -> threading.Thread:
    def run():
        for i in range(n):
            hub.publish(topic, {"i": i, "p": payload})
            time.sleep(every_s)

    th = threading.Thread(target=run)
    th.start()
    return th


def test_throttle_rate_spaces_messages_and_keeps_the_newest(server, raw):
    server.hub.advertise("/fast", "x/Counter")
    c = raw()
    c.send({"op": "subscribe", "topic": "/fast", "throttle_rate": 100})
    c.call("/rosapi/get_time")
    t0 = time.monotonic()
    th = _publish_from_thread(server.hub, "/fast", 60, 0.02)
    got, times = [], []  # read while the publisher runs, so arrival times are the send times
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        try:
            m = c.recv(0.5)
        except TimeoutError:
            break
        got.append(m["msg"]["i"])
        times.append(time.monotonic())
    th.join()
    took = times[-1] - t0
    assert got[0] == 0 and got[-1] == 59, "the first goes at once, the newest is delivered at the end"
    assert got == sorted(got) and len(set(got)) == len(got)
    assert 5 <= len(got) <= took / 0.1 + 3, (len(got), took)
    gaps = sorted(b - a for a, b in zip(times, times[1:], strict=False))
    assert gaps[len(gaps) // 2] >= 0.08, gaps  # median gap: the requested 100 ms


def test_queue_length_with_throttle_keeps_the_newest_few(server, raw):
    server.hub.advertise("/burst", "x/Counter")
    c = raw()
    c.send({"op": "subscribe", "topic": "/burst", "throttle_rate": 150, "queue_length": 3})
    c.call("/rosapi/get_time")
    for i in range(20):
        server.hub.publish("/burst", {"i": i})
    got = [m["msg"]["i"] for m in c.quiet(0.6)]
    assert got == [0, 17, 18, 19]


def test_queue_length_without_throttle_bounds_unsent_messages():
    async def main():
        hub = Hub(max_queue=100)
        hub.attach_loop()
        conn = hub.connect()
        await hub.receive(conn, json.dumps({"op": "subscribe", "topic": "/q", "queue_length": 2}))
        await hub.receive(conn, json.dumps({"op": "subscribe", "topic": "/other"}))
        for i in range(10):
            hub.publish("/q", {"i": i})
            hub.publish("/other", {"i": i})
        q = [json.loads(t) for t, _ in conn.queue]
        assert [m["msg"]["i"] for m in q if m["topic"] == "/q"] == [8, 9]
        assert [m["msg"]["i"] for m in q if m["topic"] == "/other"] == list(range(10))

    asyncio.run(main())


def test_fragment_size_splits_large_messages(server, raw):
    server.hub.advertise("/big", "x/Big")
    c = raw()
    c.send({"op": "subscribe", "topic": "/big", "fragment_size": 640})
    c.call("/rosapi/get_time")
    body = {"data": "z" * 3000, "n": list(range(50))}
    server.hub.publish("/big", body)
    server.hub.publish("/big", {"data": "small"})
    frames = [json.loads(f) for f in _frames(c, 0.5)]
    frags = [f for f in frames if f["op"] == "fragment"]
    assert len(frags) > 4 and all(len(f["data"]) <= 640 for f in frags)
    assert [f["num"] for f in frags] == list(range(frags[0]["total"])) and len({f["id"] for f in frags}) == 1
    whole = json.loads("".join(f["data"] for f in frags))
    assert whole == {"op": "publish", "topic": "/big", "msg": body}
    assert frames[-1] == {"op": "publish", "topic": "/big", "msg": {"data": "small"}}, "small ones go whole"
    # a service reply fragments too
    c.send({"op": "call_service", "id": "f", "service": "/rosapi/services", "fragment_size": 600})
    reply_frags = [json.loads(f) for f in _frames(c, 0.5)]
    assert len(reply_frags) > 1 and all(f["op"] == "fragment" for f in reply_frags)
    reply = json.loads("".join(f["data"] for f in reply_frags))
    assert reply["op"] == "service_response" and reply["id"] == "f" and "/rosapi/topics" in reply["values"]["services"]


def test_incoming_fragments_are_reassembled_in_any_order(raw, hub_log):
    a, b = raw(), raw()
    a.send({"op": "subscribe", "topic": "/assembled"})
    a.call("/rosapi/get_time")
    text = json.dumps({"op": "publish", "topic": "/assembled", "msg": {"data": "q" * 300}})
    pieces = [text[i:i + 40] for i in range(0, len(text), 40)]
    order = list(range(len(pieces)))[::-1]
    for k in order:
        b.send({"op": "fragment", "id": "m1", "data": pieces[k], "num": k, "total": len(pieces)})
    got = a.expect(lambda m: m.get("op") == "publish")
    assert got["msg"] == {"data": "q" * 300}
    b.send({"op": "fragment", "id": "bad", "data": "x", "num": 5, "total": 2})
    assert b.call("/rosapi/get_time")["result"]
    assert any("outside" in e for e in hub_log.errors())


def test_cbor_subscription_and_reply(server, raw):
    server.hub.advertise("/cb", "x/Mixed")
    c = raw()
    c.send({"op": "subscribe", "topic": "cb", "compression": "cbor"})
    c.call("/rosapi/get_time")
    body = {"data": "héllo", "xs": [1.5, -2.25, 1e-9], "n": 2**40, "flag": True, "nested": {"k": [None]}}
    server.hub.publish("/cb", body)
    frame = c.ws.recv(timeout=3)
    assert isinstance(frame, bytes)
    assert cbor2.loads(frame) == {"op": "publish", "topic": "cb", "msg": body}
    c.send({"op": "call_service", "id": "cb1", "service": "/rosapi/get_time", "compression": "cbor"})
    reply = cbor2.loads(c.ws.recv(timeout=3))
    assert reply["op"] == "service_response" and reply["id"] == "cb1" and reply["result"] is True


@pytest.mark.parametrize("field, value", [("throttle_rate", -5), ("queue_length", 1.5), ("fragment_size", "big"),
                                          ("compression", "zip")])
def test_bad_subscribe_options_are_logged_and_refused(raw, hub_log, field, value):
    c = raw()
    c.send({"op": "subscribe", "topic": "/opt", field: value})
    assert c.call("/rosapi/get_time")["result"]
    assert any(field in e for e in hub_log.errors())
    assert "/opt" not in c.call("/rosapi/topics", cid="t")["values"]["topics"]
