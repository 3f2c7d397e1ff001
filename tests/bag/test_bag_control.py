"""Recording a live run from the console: /mrsched/bag/start and /mrsched/bag/stop over rosbridge."""

from __future__ import annotations

import time

import pytest

from bagtools import trace
from mrsched.live.app import LiveRun
from mrsched.live.bag_control import install_bag_control
from mrsched.live.rosview import attach_ros_view
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.client import RosbridgeClient, RosbridgeError
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.rosapi import install_rosapi
from mrsched.rosbridge.server import ServerThread, create_app
from mrsched.sim import SimConfig

TOKEN = "bag-token"


def test_console_starts_and_stops_a_bag_of_the_live_run(tmp_path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    cfg = SimConfig(scheduler="fcfs", tasks=12, seed=6)
    hub = Hub()
    install_rosapi(hub)
    run = LiveRun(hub, cfg, TokenGuard(TOKEN), speed=150)
    attach_ros_view(run)
    control = install_bag_control(run, TokenGuard(TOKEN), tmp_path / "bags")
    app = create_app(hub, on_startup=[lambda: run.install().start()], static_dir=False)
    with ServerThread(app, hub) as srv, RosbridgeClient(srv.url) as c:
        with pytest.raises(RosbridgeError, match="token"):
            c.call("/mrsched/bag/start", {"name": "x"})
        with pytest.raises(RosbridgeError, match="letters, digits"):
            c.call("/mrsched/bag/start", {"token": TOKEN, "name": "../escape"})
        started = c.call("/mrsched/bag/start", {"token": TOKEN, "name": "part"})
        assert started["path"] == str(tmp_path / "bags" / "part.mcap")
        with pytest.raises(RosbridgeError, match="already"):
            c.call("/mrsched/bag/start", {"token": TOKEN, "name": "other"})
        time.sleep(1.5)
        assert c.call("/mrsched/bag/status")["recording"] is True
        stopped = c.call("/mrsched/bag/stop", {"token": TOKEN})
        assert c.call("/mrsched/bag/status")["recording"] is False
        with pytest.raises(RosbridgeError, match="no bag"):
            c.call("/mrsched/bag/stop", {"token": TOKEN})
        run.stop()
    assert control.recorder is None
    assert stopped["seconds"] >= 20, stopped
    expected = trace(cfg)
    with AnyReader([tmp_path / "bags" / "part.mcap"], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        conns = [c for c in reader.connections if c.topic == "/mrsched/ros/poses"]
        assert conns[0].msgcount == stopped["seconds"]
        secs = []
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            t = msg.header.stamp.sec
            secs.append(t)
            assert [(p.position.x, p.position.y) for p in msg.poses] == [tuple(map(float, xy)) for xy in expected[t]]
    assert secs == list(range(secs[0], secs[0] + len(secs))) and secs[0] > 0, "one per second, from mid-run"


def test_without_run_out_the_console_cannot_record(tmp_path):
    hub = Hub()
    run = LiveRun(hub, SimConfig(tasks=3), TokenGuard(TOKEN))
    control = install_bag_control(run, TokenGuard(TOKEN), None)
    from mrsched.rosbridge.hub import ServiceError

    with pytest.raises(ServiceError, match="--run-out"):
        control.start("x")
