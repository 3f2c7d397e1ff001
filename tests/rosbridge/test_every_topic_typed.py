"""Every topic the apps publish (the live console, its ROS view, the study) carries a type with a full definition:
listed by /rosapi/topics_and_raw_types (the study's per-session topic, hidden, by /rosapi/message_details alone),
parsed by @foxglove/rosmsg as Foxglove parses it, and every message received has exactly its definition's fields
and types (tests/node/interop.mjs)."""

from __future__ import annotations

import threading

from test_node_interop import run_interop

from mrsched.live.app import LiveRun
from mrsched.live.rosview import attach_ros_view
from mrsched.live.topics import STATE_TOPICS, STATIC_TOPICS, TYPES
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.client import RosbridgeClient
from mrsched.rosbridge.msgdefs import packaged
from mrsched.sim.config import SimConfig
from servertools import TOKEN, RawClient


def _busy_run(hub) -> LiveRun:
    """A paused live run with something in every list: overrides applied, commands, faults, a hand assignment."""
    run = LiveRun(hub, SimConfig(scenario="paper", planner="astar", scheduler="darts", tasks=30, seed=2),
                  TokenGuard(TOKEN), paused=True)
    sim = run.sim
    for _ in range(250):
        sim.step()
    run.pin(0, sim.view().drops[0].waiting[0].robot if sim.view().drops[0].waiting else 0)
    run.set_order(1, [4, 0, 1, 2, 3], 3)
    run.set_speed(5)
    run.hold_arrivals(1)
    run.operator_fault("robot", 3, True)
    run.operator_fault("cells", [[12, 8], [12, 9]], True)
    run.operator_fault("drop", 2, True)
    for _ in range(250):
        sim.step()
    return run


def test_every_topic_of_both_apps_is_typed_and_its_messages_fit(server):
    run = _busy_run(server.hub)
    assert run.override.applied_overrides() and run.sim.fault_log()
    run.install()
    attach_ros_view(run)
    with RosbridgeClient(server.url) as c:  # a study session with a finished trial: its state topic has one
        p = c.call("/study/admin/create_participant", {"token": server.token, "order": "2,3,1"})
        c.call("/study/consent", {"key": p["key"], "agree": True})
        c.call("/study/demographics", {"key": p["key"], "age_band": "25-34", "gender": "woman",
                                       "robot_experience": "some", "vr_experience": "none"})
        sid = p["sessions"][0]["session"]
        start = c.call("/study/start", {"key": p["key"], "session": sid})
        done = threading.Event()
        c.subscribe(start["topic"], lambda m: m["trials_done"] >= 1 and not m["busy"] and done.set())
        c.call("/study/press", {"key": p["key"], "session": sid, "station": 1})
        assert done.wait(10)
        study_topic = start["topic"]
        rep = run_interop(server, "definitions", [(study_topic, "mrsched_msgs/msg/StudyState")])

    listed = dict(zip(rep["raw_types"]["topics"], rep["raw_types"]["types"], strict=True))
    console = {f"/mrsched/{n}" for n in (*STATE_TOPICS, *STATIC_TOPICS)}
    assert console <= set(listed), console - set(listed)
    assert study_topic not in listed  # hidden: its name carries the session's secret
    for name in (*STATE_TOPICS, *STATIC_TOPICS):  # the types the console's code names are the ones listed
        assert listed[f"/mrsched/{name}"] == TYPES[name]
    for topic, entry in rep["definitions"].items():
        assert entry["parsed"] and entry["details_agree"], (topic, entry)
        assert entry["fields"] == [f.name for f in packaged().require(entry["type"]).fields], topic
    # a message arrived on every listed topic and on the study's, and each fits its definition exactly
    assert set(rep["samples"]) == (set(listed) - {"/rosout"}) | {study_topic}
    for topic, sample in rep["samples"].items():
        assert sample["mismatches"] == [], (topic, sample["mismatches"][:5])
    untyped = [t for t in listed.values() if t.startswith("std_msgs/msg/String")]
    assert untyped == [], "no JSON-in-a-string topics"

    # the state is the server's alone: a client cannot put a forged state in front of the supervisor
    forger = RawClient(server.url)
    forger.send({"op": "set_level", "level": "error"})
    for i, topic in enumerate(("/mrsched/robots", "/mrsched/ros/poses")):
        forger.send({"op": "advertise", "id": f"a{i}", "topic": topic, "type": listed[topic]})
        forger.send({"op": "publish", "id": f"p{i}", "topic": topic, "msg": {}})
        for op in "ap":
            st = forger.expect(lambda m, k=f"{op}{i}": m.get("op") == "status" and m.get("id") == k)
            assert st["level"] == "error" and "only the server publishes on this topic" in st["msg"]
    forger.close()
    run.stop()
