"""Message definitions over rosbridge: /rosapi/topics_and_raw_types and /rosapi/message_details, typed topics
(exactly the defined fields), cbor-raw (CDR bytes), and the definitions as @foxglove/rosmsg parses them."""

from __future__ import annotations

import asyncio
import json

import cbor2
import pytest

from mrsched.live.rosview import ROS_TYPES, RosViewPublisher, robot_path_topic
from mrsched.rosbridge.hub import Hub, ProtocolError
from mrsched.rosbridge.msgdefs import SEPARATOR, packaged, parse_msg
from mrsched.sim import SimConfig, Simulation


def sections(full_text: str) -> dict[str, str]:
    """rosapi's full text split back into {type: text}; the root is under ''."""
    out, name = {}, ""
    chunks = full_text.split(f"\n{SEPARATOR}\n")
    out[name] = chunks[0]
    for chunk in chunks[1:]:
        head, _, body = chunk.partition("\n")
        assert head.startswith("MSG: "), head
        out[head[5:]] = body
    return out


def test_topics_and_raw_types_lists_typed_topics_with_their_full_definitions(server, raw):
    server.hub.advertise("/typed/poses", "geometry_msgs/PoseArray", typed=True)
    server.hub.advertise("/untyped/json", "x_msgs/FreeForm")  # a type no definition describes
    c = raw()
    c.send({"op": "advertise", "topic": "/client/str", "type": "std_msgs/msg/String"})
    c.call("/rosapi/get_time")
    r = c.call("/rosapi/topics_and_raw_types", cid="r")["values"]
    pairs = dict(zip(r["topics"], r["types"], strict=True))
    assert pairs["/typed/poses"] == "geometry_msgs/msg/PoseArray" and pairs["/client/str"] == "std_msgs/msg/String"
    assert pairs["/rosout"] == "rcl_interfaces/msg/Log"
    assert "/untyped/json" not in pairs, "a topic no definition describes is left out"
    assert "/untyped/json" in c.call("/rosapi/topics", cid="t")["values"]["topics"]
    text = r["typedefs_full_text"][r["topics"].index("/typed/poses")]
    parts = sections(text)
    assert set(parts) == {"", "std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Pose",
                          "geometry_msgs/Point", "geometry_msgs/Quaternion"}
    assert [f.name for f in parse_msg("geometry_msgs/PoseArray", parts[""]).fields] == ["header", "poses"]
    assert [f.name for f in parse_msg("builtin_interfaces/Time", parts["builtin_interfaces/Time"]).fields] == \
        ["sec", "nanosec"]
    assert text.count("MSG: ") == 5, "each dependency once"


def test_message_details_gives_rosapis_typedefs(raw):
    c = raw()
    r = c.call("/rosapi/message_details", {"type": "visualization_msgs/msg/Marker"})
    assert r["result"], r
    defs = {d["type"]: d for d in r["values"]["typedefs"]}
    first = r["values"]["typedefs"][0]
    assert first["type"] == "visualization_msgs/Marker"
    i = first["fieldnames"].index("points")
    assert first["fieldtypes"][i] == "geometry_msgs/Point" and first["fieldarraylen"][i] == 0
    assert first["fieldarraylen"][first["fieldnames"].index("header")] == -1
    assert dict(zip(first["constnames"], first["constvalues"], strict=True))["LINE_LIST"] == "5"
    assert {"std_msgs/Header", "geometry_msgs/Pose", "std_msgs/ColorRGBA", "builtin_interfaces/Duration"} <= set(defs)
    assert defs["std_msgs/ColorRGBA"]["examples"] == ["0.0"] * 4
    bad = c.call("/rosapi/message_details", {"type": "no_pkg/Nothing"}, cid="b")
    assert bad["result"] is False and "unknown message type" in bad["values"]


def test_typed_topics_carry_exactly_the_defined_fields(server, raw, hub_log):
    hub = server.hub
    hub.advertise("/typed/point", "geometry_msgs/Point", typed=True)
    c = raw()
    c.send({"op": "subscribe", "topic": "/typed/point"})
    c.call("/rosapi/get_time")
    hub.publish("/typed/point", {"x": 1, "z": None})
    assert c.expect(lambda m: m.get("op") == "publish")["msg"] == {"x": 1.0, "y": 0.0, "z": 0.0}
    hub.publish("/typed/point", {"x": 1.0, "w": 2.0})  # no such field: refused, logged, nothing sent
    hub.publish("/typed/point", {"x": "one"})
    assert c.quiet(0.3) == []
    errs = hub_log.errors()
    assert any("has no field 'w'" in e for e in errs) and any("expected a finite float64" in e for e in errs)
    # a client's typed topic is held to its definition too, as rosbridge_suite does
    c.send({"op": "advertise", "topic": "/typed/str", "type": "std_msgs/String"})
    c.send({"op": "subscribe", "topic": "/typed/str"})
    c.send({"op": "publish", "topic": "/typed/str", "msg": {"data": 5}})
    c.send({"op": "publish", "topic": "/typed/str", "msg": {"data": "ok"}})
    assert [m["msg"] for m in c.quiet(0.5) if m.get("op") == "publish"] == [{"data": "ok"}]
    with pytest.raises(ProtocolError, match="no definition"):
        hub.advertise("/typed/bad", "mrsched_msgs/NoSuchType", typed=True)


def test_cbor_raw_subscription_gets_cdr_bytes_of_the_message(server, raw):
    from rosbags.typesys import Stores, get_typestore

    hub = server.hub
    hub.advertise("/typed/pose_array", "geometry_msgs/PoseArray", typed=True)
    c = raw()
    c.send({"op": "subscribe", "topic": "/typed/pose_array", "compression": "cbor-raw"})
    c.call("/rosapi/get_time")
    msg = {"header": {"stamp": {"sec": 7, "nanosec": 9}, "frame_id": "map"},
           "poses": [{"position": {"x": 2.0, "y": 3.0, "z": 0.0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}]}
    hub.publish("/typed/pose_array", msg)
    frame = cbor2.loads(c.ws.recv(timeout=3))
    assert frame["op"] == "publish" and set(frame["msg"]) == {"secs", "nsecs", "bytes"}
    store = get_typestore(Stores.ROS2_HUMBLE)
    decoded = store.deserialize_cdr(frame["msg"]["bytes"], "geometry_msgs/msg/PoseArray")
    assert decoded.header.stamp.sec == 7 and decoded.header.frame_id == "map"
    assert (decoded.poses[0].position.x, decoded.poses[0].position.y, decoded.poses[0].orientation.w) == (2, 3, 1)


def test_every_ros_view_message_fits_its_definition():
    defs = packaged()
    sim = Simulation(SimConfig(tasks=8, seed=5))
    sim.add_observer(RosViewPublisher(Hub(), sim))  # it publishes after every step it observes
    from mrsched.live.rosview import static_messages, view_messages

    for _ in range(150):
        sim.step()
    msgs = {**view_messages(sim), **static_messages(sim)}
    assert set(msgs) == set(ROS_TYPES)
    for name, msg in msgs.items():
        assert defs.conform(ROS_TYPES[name], msg) == msg, name


def test_foxglove_rosmsg_parses_every_listed_definition_and_messages_match_them(server):
    from test_node_interop import run_interop

    sim = Simulation(SimConfig(tasks=10, seed=3))
    for _ in range(60):
        sim.step()

    async def install():
        RosViewPublisher(server.hub, sim).install()

    fut = asyncio.run_coroutine_threadsafe(install(), server.hub.loop)
    fut.result(5)
    rep = run_interop(server, "definitions")
    listed = rep["raw_types"]["topics"]
    assert {f"/mrsched/ros/{n}" for n in ROS_TYPES} | {"/rosout"} <= set(listed)
    for topic, entry in rep["definitions"].items():
        assert entry["parsed"], (topic, entry)
        want = [f.name for f in packaged().require(entry["type"]).fields]
        assert entry["fields"] == want, topic
    paths = {f"/mrsched/ros/{robot_path_topic(r)}" for r in range(sim.n)}  # nav_msgs/Path, one per robot
    assert set(rep["samples"]) == {f"/mrsched/ros/{n}" for n in ROS_TYPES} | paths
    for topic, sample in rep["samples"].items():
        assert sample["mismatches"] == [], (topic, sample["mismatches"][:5])
    assert json.dumps(rep["definitions"]["/rosout"]["fields"]) == json.dumps(
        ["stamp", "level", "name", "msg", "file", "function", "line"])


def test_cbor_raw_without_a_definition_falls_back_to_cbor_and_says_so_once(server, raw, hub_log):
    server.hub.advertise("/untyped/state", "x/State")
    c = raw()
    c.send({"op": "subscribe", "topic": "/untyped/state", "compression": "cbor-raw"})
    c.call("/rosapi/get_time")
    for i in range(3):
        server.hub.publish("/untyped/state", {"i": i})
    got = [cbor2.loads(c.ws.recv(timeout=3)) for _ in range(3)]
    assert [m["msg"] for m in got] == [{"i": 0}, {"i": 1}, {"i": 2}]
    warnings = [r.getMessage() for r in hub_log.records if "instead of cbor-raw" in r.getMessage()]
    assert len(warnings) == 1 and "/untyped/state" in warnings[0]


def test_a_ros1_time_is_taken_on_a_typed_topic():
    """roslibpy's Header/Time send {secs, nsecs}; a typed topic takes them as ROS 2's {sec, nanosec}."""
    defs = packaged()
    got = defs.conform("std_msgs/Header", {"stamp": {"secs": 3, "nsecs": 4}, "frame_id": "base"})
    assert got == {"stamp": {"sec": 3, "nanosec": 4}, "frame_id": "base"}
    with pytest.raises(ProtocolError, match="no field 'bogus'"):
        defs.conform("std_msgs/Header", {"stamp": {"secs": 3, "bogus": 1}})
