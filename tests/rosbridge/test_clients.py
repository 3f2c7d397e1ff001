"""Real rosbridge clients against the server: roslibpy (Python, twisted/autobahn) and roslib (npm, Node)."""

from __future__ import annotations

import json
import subprocess
import threading
import time

import pytest

from servertools import NODE_DIR, TOKEN, node_path


def _wait(pred, timeout=5.0):
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def subscribers(server, topic: str) -> int:
    return server.hub.subscribers(topic)


@pytest.fixture
def ros_pair(server):
    import roslibpy
    clients = []
    for _ in range(2):
        r = roslibpy.Ros(host="127.0.0.1", port=server.port)
        r.run(timeout=10)
        clients.append(r)
    yield roslibpy, clients[0], clients[1]
    for r in clients:
        r.close()


def test_roslibpy_topics_services_and_rosapi(ros_pair, server):
    roslibpy, a, b = ros_pair
    assert "/py_chatter" not in a.get_topics()
    got_a, got_b = [], []
    sub_a = roslibpy.Topic(a, "/py_chatter", "std_msgs/String")
    sub_a.subscribe(got_a.append)
    sub_b = roslibpy.Topic(b, "py_chatter", "std_msgs/msg/String")
    sub_b.subscribe(got_b.append)
    assert _wait(lambda: subscribers(server, "/py_chatter") == 2)
    pub = roslibpy.Topic(a, "/py_chatter", "std_msgs/String")
    pub.advertise()
    assert _wait(lambda: server.hub.advertisers("/py_chatter") == 1)
    for i in range(3):
        pub.publish(roslibpy.Message({"data": f"m{i}"}))
    assert _wait(lambda: len(got_a) == 3 and len(got_b) == 3)
    assert [m["data"] for m in got_a] == ["m0", "m1", "m2"] == [m["data"] for m in got_b]
    assert "/py_chatter" in a.get_topics()
    assert a.get_topic_type("/py_chatter") in ("std_msgs/String", "std_msgs/msg/String")

    # b advertises a service, a calls it
    def add(request, response):
        response["sum"] = request["a"] + request["b"]
        return True

    srv = roslibpy.Service(b, "/py_add", "rospy_tutorials/AddTwoInts")
    srv.advertise(add)
    assert _wait(lambda: "/py_add" in a.get_services())
    res = roslibpy.Service(a, "/py_add", "rospy_tutorials/AddTwoInts").call(
        roslibpy.ServiceRequest({"a": 20, "b": 22}), timeout=5)
    assert res["sum"] == 42

    # a handler answering False (roslibpy sends result: false): the caller still gets its values
    def add_falsy(request, response):
        response["sum"] = request["a"] + request["b"]
        return False

    srv_f = roslibpy.Service(b, "/py_add_falsy", "rospy_tutorials/AddTwoInts")
    srv_f.advertise(add_falsy)
    assert _wait(lambda: "/py_add_falsy" in a.get_services())
    res = roslibpy.Service(a, "/py_add_falsy", "rospy_tutorials/AddTwoInts").call(
        roslibpy.ServiceRequest({"a": 1, "b": 2}), timeout=5)
    assert res["sum"] == 3
    res = roslibpy.Service(b, "/py_add_falsy", "rospy_tutorials/AddTwoInts").call(  # the provider's own call
        roslibpy.ServiceRequest({"a": 2, "b": 40}), timeout=5)
    assert res["sum"] == 42

    # rosapi: time and params (JSON strings on the wire)
    t = a.get_time()
    assert abs(t["secs"] + t["nsecs"] / 1e9 - time.time()) < 5
    # params writes need the operator token (roslibpy's Param.set cannot send one: refused)
    from roslibpy.core import RosTimeoutError, ServiceException

    p = roslibpy.Param(a, "/py/param")
    with pytest.raises(ServiceException, match="operator token required"):
        p.set({"speed": 1.5}, timeout=5)
    setter = roslibpy.Service(a, "/rosapi/set_param", "rosapi/SetParam")
    value = json.dumps({"speed": 1.5, "names": ["a", "b"]})
    setter.call(roslibpy.ServiceRequest({"name": "/py/param", "value": value, "token": TOKEN}), timeout=5)
    assert _wait(lambda: "/py/param" in server.hub.params)
    assert roslibpy.Param(b, "py/param").get(timeout=5) == {"speed": 1.5, "names": ["a", "b"]}
    assert "/py/param" in a.get_params()
    with pytest.raises(ServiceException, match="invalid operator token"):
        roslibpy.Service(b, "/rosapi/delete_param", "rosapi/DeleteParam").call(
            roslibpy.ServiceRequest({"name": "/py/param", "token": "guess"}), timeout=5)
    roslibpy.Service(b, "/rosapi/delete_param", "rosapi/DeleteParam").call(
        roslibpy.ServiceRequest({"name": "/py/param", "token": TOKEN}), timeout=5)
    assert _wait(lambda: "/py/param" not in server.hub.params)

    # a call to an unknown service reports failure
    with pytest.raises((ServiceException, RosTimeoutError)):
        roslibpy.Service(a, "/no/such", "std_srvs/Trigger").call(roslibpy.ServiceRequest({}), timeout=5)


def test_roslibpy_receives_server_publishes_from_a_thread(ros_pair, server):
    roslibpy, a, _ = ros_pair
    server.hub.advertise("/sim/state", "mrsched_msgs/State", latch=True)
    got = []
    roslibpy.Topic(a, "/sim/state", "mrsched_msgs/State").subscribe(got.append)
    assert _wait(lambda: subscribers(server, "/sim/state") == 1)

    def simulation():
        for i in range(20):
            server.hub.publish("/sim/state", {"step": i})

    th = threading.Thread(target=simulation)
    th.start()
    th.join()
    assert _wait(lambda: got and got[-1]["step"] == 19)
    assert [m["step"] for m in got] == sorted(m["step"] for m in got)


@pytest.fixture
def open_server():
    """A plain rosbridge (rosapi with params anyone may write, as rosbridge_suite has them): roslib's Param.set
    sends no token."""
    from types import SimpleNamespace

    from mrsched.rosbridge.hub import Hub
    from mrsched.rosbridge.rosapi import install_rosapi
    from mrsched.rosbridge.server import ServerThread, create_app

    hub = Hub()
    install_rosapi(hub, open_params=True)
    srv = ServerThread(create_app(hub, static_dir=False), hub).start()
    yield SimpleNamespace(url=srv.url, hub=hub)
    srv.stop()


def test_roslib_node_client(open_server):
    server = open_server
    node = node_path()
    if not (NODE_DIR / "node_modules" / "roslib").is_dir():
        from servertools import require_tool

        require_tool(None, "npm package roslib (tests/node/node_modules)")
    proc = subprocess.run([node, str(NODE_DIR / "roslib_client.mjs"), server.url], capture_output=True,
                          text=True, timeout=60, cwd=NODE_DIR)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rep = json.loads(proc.stdout.strip().splitlines()[-1])
    assert rep["topics_initial"]["topics"] == ["/rosout"]
    assert rep["received_by_sender"] == ["one", "two", "three"] == rep["received_by_other"]
    assert rep["latched"] == ["kept"]
    assert rep["add"] == {"sum": 42}
    assert {"/node_chatter", "/node_latched", "/rosout"} <= set(rep["topics_after"]["topics"])
    assert "/node_add" in rep["services"] and "/rosapi/get_param" in rep["services"]
    t = rep["time"]["time"]
    assert t["secs"] == t["sec"] and abs(t["secs"] - time.time()) < 10
    assert rep["param"] == {"gains": [1, 2.5], "name": "x"}
    assert rep["param_after_delete"] is None
    assert "unknown service" in rep["unknown"]
