"""A live supervisor run seen by ROS tools: its typed /mrsched/ros topics over rosbridge, and its MCAP bag."""

from __future__ import annotations

import subprocess
import sys
import time

from bagtools import trace
from mrsched.live.app import LiveRun
from mrsched.live.rosview import ROS_TYPES, attach_ros_view
from mrsched.live.rosview.bag import attach_bag
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.client import RosbridgeClient
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.rosapi import install_rosapi
from mrsched.rosbridge.server import ServerThread, create_app
from mrsched.sim import SimConfig


def test_live_run_publishes_the_ros_view_and_records_a_bag(tmp_path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    cfg = SimConfig(scheduler="darts", tasks=8, seed=4)
    hub = Hub()
    install_rosapi(hub)
    run = LiveRun(hub, cfg, TokenGuard("t"), speed=400)
    attach_ros_view(run, rate_hz=20)
    rec = attach_bag(run, tmp_path / "live.mcap")
    app = create_app(hub, on_startup=[lambda: run.install().start()], static_dir=False)
    got: dict[str, dict] = {}
    with ServerThread(app, hub) as srv:
        client = RosbridgeClient(srv.url)
        try:
            listed = client.call("/rosapi/topics_and_raw_types")
            assert {f"/mrsched/ros/{n}" for n in ROS_TYPES} <= set(listed["topics"])
            for name in ("poses", "metrics", "markers"):
                client.subscribe(f"/mrsched/ros/{name}", lambda m, n=name: got.__setitem__(n, m))
            assert run.join(60), "the live run finished"
            deadline = time.monotonic() + 5
            while (got.get("metrics", {}).get("tasks_done") != 8) and time.monotonic() < deadline:
                time.sleep(0.05)
        finally:
            client.close()
            run.stop()
    path = rec.close()
    assert got["metrics"]["tasks_done"] == 8 and got["metrics"]["tasks"] == 8
    assert len(got["poses"]["poses"]) == len(run.sim.view().robots)
    assert {m["ns"] for m in got["markers"]["markers"]} >= {"robots", "bays", "fixed_base"}
    T = run.sim.t
    expected = trace(cfg)
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        conns = [c for c in reader.connections if c.topic == "/mrsched/ros/poses"]
        assert conns[0].msgcount == T + 1
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            assert [(p.position.x, p.position.y) for p in msg.poses] == \
                [tuple(map(float, c)) for c in expected[msg.header.stamp.sec]]


def test_serve_refuses_a_bad_bag_before_starting(tmp_path):
    for args, words in ((["--bag", str(tmp_path / "a.mcap")], "give --scenario"),
                        (["--scenario", "paper", "--bag", str(tmp_path / "a.txt")], "must end in .mcap")):
        out = subprocess.run([sys.executable, "-m", "mrsched", "serve", "--port", "0", *args], capture_output=True,
                             text=True, timeout=60)
        assert out.returncode == 2 and words in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
