"""rosbridge v2 over a real socket with a raw ``websockets`` client: every op, names, types, frames."""

from __future__ import annotations

import asyncio
import contextlib
import json
import time

import pytest
from websockets.exceptions import ConnectionClosed

from mrsched.rosbridge.hub import ServiceError
from servertools import TOKEN


def test_binary_frames_with_null_id_get_text_replies(raw):
    c = raw()
    c.send({"op": "call_service", "id": None, "service": "/rosapi/get_time", "args": {}}, binary=True)
    msg = c.expect(lambda m: m.get("op") == "service_response")
    assert isinstance(c.frames[-1], str), "replies are text frames"
    assert msg["result"] is True and "id" not in msg
    t = msg["values"]["time"]
    assert t["secs"] == t["sec"] and t["nsecs"] == t["nanosec"] and abs(t["secs"] - time.time()) < 5
    # ROS#-style messages: binary, null ids and null optional fields
    c.send({"op": "advertise", "id": None, "topic": "/ros_sharp", "type": "std_msgs/String", "latch": None},
           binary=True)
    c.send({"op": "subscribe", "id": None, "topic": "/ros_sharp", "type": "std_msgs/String", "throttle_rate": 0,
            "queue_length": 1, "fragment_size": None, "compression": None}, binary=True)
    c.send({"op": "publish", "id": None, "topic": "/ros_sharp", "msg": {"data": "unity"}, "latch": None},
           binary=True)
    assert c.expect(lambda m: m.get("op") == "publish")["msg"] == {"data": "unity"}
    c.send({"op": "call_service", "id": None, "service": "/rosapi/topics", "args": None, "timeout": None},
           binary=True)
    assert "/ros_sharp" in c.expect(lambda m: m.get("op") == "service_response")["values"]["topics"]
    # binary subscribe + publish with id null, too
    c.send({"op": "subscribe", "id": None, "topic": "bin_topic", "type": "std_msgs/String"}, binary=True)
    c.send({"op": "publish", "id": None, "topic": "/bin_topic", "msg": {"data": "x"}}, binary=True)
    got = c.expect(lambda m: m.get("op") == "publish")
    assert got == {"op": "publish", "topic": "bin_topic", "msg": {"data": "x"}}


def test_publish_reaches_every_subscriber_in_their_spelling(raw):
    a, b = raw(), raw()
    a.send({"op": "subscribe", "id": "s1", "topic": "/chatter", "type": "std_msgs/String"})
    b.send({"op": "subscribe", "id": "s2", "topic": "chatter", "type": "std_msgs/msg/String"})
    a.call("/rosapi/topics")  # round trip: subscriptions are in place
    b.call("/rosapi/topics")
    a.send({"op": "advertise", "topic": "chatter", "type": "std_msgs/msg/String"})
    a.send({"op": "publish", "topic": "chatter", "msg": {"data": "hello"}})
    assert a.expect(lambda m: m.get("op") == "publish") == {
        "op": "publish", "topic": "/chatter", "msg": {"data": "hello"}}  # the sender's own connection too
    assert b.expect(lambda m: m.get("op") == "publish")["topic"] == "chatter"
    topics = a.call("/rosapi/topics")["values"]
    assert "/chatter" in topics["topics"] and "/rosout" in topics["topics"]
    assert topics["types"][topics["topics"].index("/chatter")] in ("std_msgs/String", "std_msgs/msg/String")
    assert a.call("/rosapi/topic_type", {"topic": "chatter"})["values"]["type"].endswith("String")


def test_type_conflict_is_logged_and_rejected(raw, hub_log):
    a, b = raw(), raw()
    a.send({"op": "advertise", "topic": "/typed", "type": "std_msgs/String"})
    b.send({"op": "subscribe", "topic": "/typed", "type": "geometry_msgs/Twist"})
    b.call("/rosapi/topics")
    assert any("has type" in e for e in hub_log.errors())
    a.send({"op": "publish", "topic": "/typed", "msg": {"data": "x"}})
    assert b.quiet(0.3) == []


def test_non_ascii_payload_goes_out_as_ascii(raw):
    c = raw()
    c.send({"op": "subscribe", "topic": "/u"})
    c.call("/rosapi/topics")
    c.send(json.dumps({"op": "publish", "topic": "/u", "msg": {"data": "héllo ✓ 漢"}}, ensure_ascii=False))
    msg = c.expect(lambda m: m.get("op") == "publish")
    assert msg["msg"]["data"] == "héllo ✓ 漢"
    assert c.frames[-1].isascii()


def test_latching_on_advertise_and_on_publish(raw):
    a = raw()
    a.send({"op": "advertise", "topic": "/latched_adv", "type": "std_msgs/String", "latch": True})
    a.send({"op": "publish", "topic": "/latched_adv", "msg": {"data": "first"}})
    a.send({"op": "publish", "topic": "/latched_adv", "msg": {"data": "last"}})
    a.send({"op": "advertise", "topic": "/latched_pub", "type": "std_msgs/String"})
    a.send({"op": "publish", "topic": "/latched_pub", "msg": {"data": "kept"}, "latch": True})
    a.send({"op": "advertise", "topic": "/plain", "type": "std_msgs/String"})
    a.send({"op": "publish", "topic": "/plain", "msg": {"data": "gone"}})
    a.call("/rosapi/topics")
    late = raw()
    for t in ("latched_adv", "/latched_pub", "/plain"):
        late.send({"op": "subscribe", "topic": t})
    got = late.quiet(0.5)
    assert {(m["topic"], m["msg"]["data"]) for m in got} == {("latched_adv", "last"), ("/latched_pub", "kept")}


def test_unsubscribe_by_id_and_all(raw):
    a, b = raw(), raw()
    a.send({"op": "subscribe", "id": "one", "topic": "/multi"})
    a.send({"op": "subscribe", "id": "two", "topic": "/multi"})
    a.send({"op": "unsubscribe", "id": "one", "topic": "/multi"})
    a.call("/rosapi/topics")
    b.send({"op": "publish", "topic": "/multi", "msg": {"n": 1}})
    got = a.quiet(0.4)
    assert [m["msg"] for m in got] == [{"n": 1}], "one message per client, 'two' still subscribed"
    a.send({"op": "subscribe", "id": "three", "topic": "/multi"})
    a.send({"op": "unsubscribe", "topic": "multi"})  # no id: all of this client's subscriptions
    a.call("/rosapi/topics")
    b.send({"op": "publish", "topic": "/multi", "msg": {"n": 2}})
    assert a.quiet(0.4) == []


def test_client_advertised_service_is_forwarded(raw):
    provider, caller = raw(), raw()
    provider.send({"op": "advertise_service", "service": "add_two_ints", "type": "rospy_tutorials/AddTwoInts"})
    provider.call("/rosapi/services")
    assert "/add_two_ints" in caller.call("/rosapi/services")["values"]["services"]
    caller.send({"op": "call_service", "id": "x1", "service": "/add_two_ints", "args": {"a": 2, "b": 3}})
    fwd = provider.expect(lambda m: m.get("op") == "call_service")
    assert fwd["service"] == "add_two_ints" and fwd["args"] == {"a": 2, "b": 3}
    provider.send({"op": "service_response", "id": fwd["id"], "service": fwd["service"],
                   "values": {"sum": 5}, "result": True})
    resp = caller.expect(lambda m: m.get("id") == "x1")
    assert resp == {"op": "service_response", "id": "x1", "service": "/add_two_ints", "values": {"sum": 5},
                    "result": True}
    # result false with object values: the values are the response, as rosbridge_suite forwards them
    caller.send({"op": "call_service", "id": "x1b", "service": "/add_two_ints", "args": {"a": 2, "b": 2}})
    fwd = provider.expect(lambda m: m.get("op") == "call_service")
    provider.send({"op": "service_response", "id": fwd["id"], "values": {"sum": 4}, "result": False})
    resp = caller.expect(lambda m: m.get("id") == "x1b")
    assert resp["result"] is True and resp["values"] == {"sum": 4}
    # a failing provider answer arrives as an error string with result false
    caller.send({"op": "call_service", "id": "x2", "service": "add_two_ints", "args": {"a": 1}})
    fwd = provider.expect(lambda m: m.get("op") == "call_service")
    provider.send({"op": "service_response", "id": fwd["id"], "values": "b missing", "result": False})
    resp = caller.expect(lambda m: m.get("id") == "x2")
    assert resp["result"] is False and resp["values"] == "b missing"
    # the call times out when the provider stays silent; unadvertised afterwards -> unknown
    t0 = time.monotonic()
    resp = caller.call("/add_two_ints", {"a": 1, "b": 1}, cid="x3", timeout=0.3)
    assert resp["result"] is False and "timed out" in resp["values"] and time.monotonic() - t0 < 2
    provider.send({"op": "unadvertise_service", "service": "/add_two_ints"})
    provider.call("/rosapi/services")
    resp = caller.call("/add_two_ints", {}, cid="x4")
    assert resp["result"] is False and "unknown service" in resp["values"]


def test_provider_disconnect_fails_pending_calls(raw):
    provider, caller = raw(), raw()
    provider.send({"op": "advertise_service", "service": "/slow", "type": "std_srvs/Trigger"})
    provider.call("/rosapi/services")
    caller.send({"op": "call_service", "id": "p1", "service": "/slow", "args": {}})
    provider.expect(lambda m: m.get("op") == "call_service")
    provider.close()
    resp = caller.expect(lambda m: m.get("id") == "p1")
    assert resp["result"] is False and "disconnected" in resp["values"]


def test_disconnect_cleans_up_everything(raw, server):
    a, b = raw(), raw()
    a.send({"op": "advertise", "topic": "/owned", "type": "std_msgs/String", "latch": True})
    a.send({"op": "publish", "topic": "/owned", "msg": {"data": "x"}})
    a.send({"op": "subscribe", "topic": "/watched"})
    a.send({"op": "advertise_service", "service": "/owned_srv", "type": "std_srvs/Trigger"})
    a.call("/rosapi/topics")
    names = b.call("/rosapi/topics")["values"]["topics"]
    assert {"/owned", "/watched"} <= set(names)
    a.close()
    deadline = time.monotonic() + 3
    while server.hub.connections > 1 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert server.hub.connections == 1
    names = b.call("/rosapi/topics", cid="2")["values"]["topics"]
    assert "/owned" not in names and "/watched" not in names
    assert "/owned_srv" not in b.call("/rosapi/services", cid="3")["values"]["services"]
    b.send({"op": "subscribe", "topic": "/owned"})
    assert b.quiet(0.3) == [], "the latched message went away with its publisher"


def test_rosapi_params_are_json_strings(raw):
    c = raw()
    assert c.call("/rosapi/set_param", {"name": "gain", "value": json.dumps({"k": [1, 2]}), "token": TOKEN}
                  )["result"]
    got = c.call("/rosapi/get_param", {"name": "/gain"}, cid="2")["values"]
    assert json.loads(got["value"]) == {"k": [1, 2]}
    assert c.call("/rosapi/get_param_names", cid="3")["values"]["names"] == ["/gain"]
    assert c.call("/rosapi/has_param", {"name": "gain"}, cid="4")["values"]["exists"] is True
    assert c.call("/rosapi/delete_param", {"name": "gain", "token": TOKEN}, cid="5")["result"]
    assert json.loads(c.call("/rosapi/get_param", {"name": "gain"}, cid="6")["values"]["value"]) is None
    dflt = c.call("/rosapi/get_param", {"name": "gain", "default": "3.5"}, cid="7")["values"]["value"]
    assert json.loads(dflt) == 3.5
    bad = c.call("/rosapi/set_param", {"name": "gain", "value": "{not json", "token": TOKEN}, cid="8")
    assert bad["result"] is False and "JSON" in bad["values"]


def test_python_handlers_sync_async_errors_and_timeout(server, raw):
    async def slow(args, ctx):
        await asyncio.sleep(5)
        return {}

    def boom(args, ctx):
        raise ServiceError("nope")

    def bad(args, ctx):
        return ["not", "a", "dict"]

    server.hub.advertise_service("/py/slow", "std_srvs/Trigger", slow)
    server.hub.advertise_service("/py/boom", "std_srvs/Trigger", boom)
    server.hub.advertise_service("/py/bad", "std_srvs/Trigger", bad)
    server.hub.advertise_service("/py/echo", "x/Echo", lambda a, c: {"args": a, "client": c.client})
    c = raw()
    r = c.call("py/echo", {"k": 1})
    assert r["result"] and r["values"]["args"] == {"k": 1} and r["service"] == "py/echo"
    r = c.call("/py/echo", [], cid="list")  # ROS 1 style empty positional args
    assert r["result"] and r["values"]["args"] == {}
    r = c.call("/py/boom", cid="b")
    assert r == {"op": "service_response", "id": "b", "service": "/py/boom", "values": "nope", "result": False}
    r = c.call("/py/bad", cid="d")
    assert r["result"] is False and isinstance(r["values"], str)
    t0 = time.monotonic()
    r = c.call("/py/slow", cid="s", timeout=0.2)
    assert r["result"] is False and "timed out" in r["values"] and time.monotonic() - t0 < 2


BAD_FRAMES = [
    "{not json",
    "[1, 2, 3]",
    '"just a string"',
    json.dumps({"op": "no_such_op"}),
    json.dumps({"no": "op"}),
    json.dumps({"op": "publish", "msg": {"data": 1}}),  # missing topic
    json.dumps({"op": "subscribe"}),
    json.dumps({"op": "advertise", "topic": ""}),
    json.dumps({"op": "publish", "topic": "/t", "msg": "not an object"}),
    json.dumps({"op": "service_response", "id": "never-asked", "values": {}}),
    json.dumps({"op": "unadvertise_service", "service": "/rosapi/topics"}),
    json.dumps({"op": "advertise_service", "service": "/rosapi/topics", "type": "x/Y"}),
    b"\xff\xfe not utf-8",
    '{"op": "publish", "topic": "/t", "msg": {"x": NaN}}',
    "[" * 100_000 + "]" * 100_000,  # nesting deeper than the parser's recursion limit
]


# frames that are not a JSON object at all (malformed, not UTF-8, NaN, too deep): one error status each
UNREADABLE = {0, 1, 2, 12, 13, 14}


@pytest.mark.parametrize("i", range(len(BAD_FRAMES)))
def test_bad_frames_are_logged_and_connection_survives(raw, hub_log, i):
    frame = BAD_FRAMES[i]
    c, other = raw(), raw()
    c.send(frame, binary=isinstance(frame, bytes))
    assert c.call("/rosapi/get_time", cid="after")["result"] is True
    assert other.call("/rosapi/get_time", cid="other")["result"] is True
    assert hub_log.errors(), "the bad frame was logged"
    statuses = [m for m in map(json.loads, c.frames) if m.get("op") == "status"]
    if i in UNREADABLE:  # as rosbridge_suite: an unreadable frame is answered even without set_level
        assert [m["level"] for m in statuses] == ["error"] and statuses[0]["msg"]
    else:  # about an op: heard only after set_level
        assert statuses == []
    assert all(json.loads(f).get("op") != "fragment" for f in c.frames)


def test_unreadable_frame_status_is_silenced_by_level_none(raw):
    c = raw()
    c.send({"op": "set_level", "level": "none"})
    c.send("{not json")
    assert c.call("/rosapi/get_time", cid="after")["result"] is True
    assert all(json.loads(f).get("op") != "status" for f in c.frames)


def test_call_service_errors_are_answered(raw):
    c = raw()
    r = c.call("/no/such/service", {})
    assert r["result"] is False and r["values"] == "unknown service /no/such/service"
    c.send({"op": "call_service", "id": "m"})  # missing service
    r = c.expect(lambda m: m.get("id") == "m")
    assert r["result"] is False and isinstance(r["values"], str)
    r = c.call("/rosapi/get_time", "not-an-object", cid="a")
    assert r["result"] is False
    r = c.call("/rosapi/get_time", {}, cid="t", timeout=-1)
    assert r["result"] is False and "timeout" in r["values"]


def test_huge_frame_is_dropped_and_connection_stays(make_server, hub_log):
    from servertools import RawClient

    srv = make_server(max_message_bytes=256 * 1024)
    c, other = RawClient(srv.url), RawClient(srv.url)
    try:
        c.send({"op": "publish", "topic": "/huge", "msg": {"data": "x" * (1024 * 1024)}})
        assert c.call("/rosapi/get_time")["result"] is True
        assert other.call("/rosapi/get_time")["result"] is True
        assert any("exceeds" in e for e in hub_log.errors())
        # over the WebSocket size limit (16 MiB) only that one connection is closed
        with pytest.raises((ConnectionClosed, TimeoutError, OSError)):
            c.send(b'{"op": "publish", "topic": "/huge", "msg": {"data": "' + b"y" * (17 << 20) + b'"}}',
                   binary=True)
            c.call("/rosapi/get_time", cid="gone")
        assert other.call("/rosapi/get_time", cid="still")["result"] is True
    finally:
        with contextlib.suppress(Exception):
            c.close()
        other.close()
