"""The live supervisor run: roslibpy sees the fleet at the published rate and cannot override without the token;
a 100× run with overrides gives records the bench tables read; live and unpaced runs agree; no backlog grows."""

from __future__ import annotations

import asyncio
import csv
import io
import json
import threading
import time

import pytest

from mrsched.errors import InputError
from mrsched.live.app import STATE_TOPICS, LiveRun, check_speed, host_live_run
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.client import RosbridgeClient, RosbridgeError
from mrsched.rosbridge.hub import Hub, encode
from mrsched.sim import SimConfig, Simulation, tasks_csv, write_run
from mrsched.sim.metrics import TASK_COLUMNS
from servertools import TOKEN


def test_roslibpy_sees_poses_at_the_published_rate_and_overrides_need_the_token(live_run):
    import roslibpy
    run, srv = live_run(SimConfig(scheduler="darts", tasks=30, seed=1), speed=20, rate_hz=10)
    ros = roslibpy.Ros(host=srv.host, port=srv.port)
    ros.run(timeout=10)
    try:
        got: list[tuple[float, dict]] = []
        lock = threading.Lock()

        def on_poses(msg):
            with lock:
                got.append((time.monotonic(), msg))

        topic = roslibpy.Topic(ros, "/mrsched/robots/poses", "geometry_msgs/PoseArray")
        topic.subscribe(on_poses)
        deadline = time.monotonic() + 10
        while run.sim.counters().moves == 0 and time.monotonic() < deadline:  # the first tasks get going
            time.sleep(0.05)
        with lock:
            got.clear()
        time.sleep(2.5)
        with lock:
            window = list(got)
        topic.unsubscribe()
        n = len(window)
        rate = (n - 1) / (window[-1][0] - window[0][0])
        assert 8.0 <= rate <= 13.0, f"{rate:.1f} Hz"
        msg = window[-1][1]
        assert msg["header"]["frame_id"] == "map" and len(msg["poses"]) == 20
        assert set(msg["poses"][0]) == {"position", "orientation"}
        pos = [tuple((p["position"]["x"], p["position"]["y"]) for p in m["poses"]) for _, m in window]
        changed = sum(a != b for a, b in zip(pos, pos[1:], strict=False))
        assert changed >= 0.7 * (n - 1), f"positions changed in {changed} of {n - 1} messages"
        stamps = [m["header"]["stamp"]["sec"] + m["header"]["stamp"]["nanosec"] / 1e9 for _, m in window]
        assert stamps == sorted(stamps) and stamps[-1] - stamps[0] >= 20 * 2.0  # 20× over ≥ 2 s

        def call(service, args):
            box, done = [], threading.Event()
            roslibpy.Service(ros, service, "mrsched_msgs/SupervisorCommand").call(
                roslibpy.ServiceRequest(args), lambda r: (box.append(("ok", r)), done.set()),
                lambda e: (box.append(("error", e)), done.set()))
            assert done.wait(5), f"{service}: no answer"
            return box[0]

        kind, why = call("/mrsched/override/pin", {"drop": 0, "robot": 0})
        assert kind == "error" and "token" in str(why)
        kind, why = call("/mrsched/pause", {"token": "wrong"})
        assert kind == "error" and "invalid operator token" in str(why)
        assert run.override.pending(0) == {"pins": [], "order": None} and not run.paused
        assert run.commands == []
        kind, res = call("/mrsched/override/pin", {"drop": 0, "robot": 0, "token": TOKEN, "who": "ros"})
        assert kind == "ok" and res["pending"]["pins"] == [0]
        assert run.commands[-1]["what"] == "pin" and run.commands[-1]["who"].startswith("ros@")
    finally:
        ros.close()


def test_live_run_at_100x_with_overrides_feeds_the_bench_tables(live_run):
    from mrsched.bench import report, tables
    run, srv = live_run(SimConfig(scheduler="darts", tasks=10, seed=1), speed=100)
    with RosbridgeClient(srv.url) as c:
        # Pin a group-5 robot at D1 and give D2 an order for the next two services.
        c.call("/mrsched/override/pin", {"token": TOKEN, "drop": 0, "robot": 19, "who": "t"})
        c.call("/mrsched/override/set_order", {"token": TOKEN, "drop": 1, "kappa": [3, 2, 1], "services": 2})
        c.call("/mrsched/override/set_order", {"token": TOKEN, "drop": 2, "kappa": [4, 0], "services": 0})
        with pytest.raises(RosbridgeError, match="kappa"):
            c.call("/mrsched/override/set_order", {"token": TOKEN, "drop": 2, "kappa": [9]})
        with pytest.raises(RosbridgeError, match="speed"):
            c.call("/mrsched/set_speed", {"token": TOKEN, "speed": 0})
        t0 = time.monotonic()
        assert run.join(20), "the run did not finish"
        wall = time.monotonic() - t0
    sim_s = run.sim.t
    assert wall >= 0.8 * sim_s / 100  # paced: 100 simulated seconds per wall second, not faster
    out = run.saved_to
    summary = json.loads((out / "summary.json").read_text())
    applied = json.loads((out / "overrides.json").read_text())
    assert summary["tasks_done"] == 10 and summary["overrides"] == len(applied) >= 2
    assert {e["what"] for e in applied} >= {"order"}
    for e in applied:
        assert {"t", "who", "what", "drop", "robot", "task", "base_robot", "overrode"} <= set(e)
    assert sum(e["what"] == "order" and e["drop"] == 1 for e in applied) <= 2
    commands = json.loads((out / "commands.json").read_text())
    assert [c["what"] for c in commands] == ["pin", "order", "order"]
    rows = list(csv.DictReader(io.StringIO((out / "tasks.csv").read_text())))
    assert list(rows[0]) == list(TASK_COLUMNS) and len(rows) == 10

    # The bench's own table builders take the live run like any grid cell, next to an unsupervised one.
    plain = Simulation(SimConfig(scheduler="darts", tasks=10, seed=1)).run()
    ident = {"planner": "astar", "seed": 1, "scenario": "paper"}
    res = report.collect([{"summary": {**summary, **ident, "scheduler": "darts+human"}, "tasks": rows,
                           "estimates": []},
                          {"summary": {**plain.summary, **ident, "scheduler": "darts"}, "tasks": [],
                           "estimates": []}], wall_s=0.0)
    cells = tables.cells_frame(res.summary, with_paper=False)
    got = cells[(cells["scheduler"] == "darts+human") & (cells["metric"] == "waiting_s")]
    assert len(got) == 1 and got["mean"].iloc[0] == pytest.approx(summary["waiting_s"])
    assert "darts+human" in tables.markdown(res.summary, with_paper=False)


def test_live_and_unpaced_runs_with_the_same_seed_agree(live_run, tmp_path):
    cfg = SimConfig(scheduler="darts", tasks=10, seed=3)
    run, _srv = live_run(cfg, speed=100, paused=True)
    time.sleep(0.2)
    assert run.sim.t == 0  # started paused
    run.resume()
    time.sleep(0.3)
    run.pause()
    time.sleep(0.2)
    t_paused = run.sim.t
    time.sleep(0.3)
    assert run.sim.t == t_paused > 0
    run.set_speed(1000)
    run.resume()
    assert run.join(20)
    unpaced = Simulation(cfg).run()
    write_run(tmp_path / "unpaced", unpaced)
    live_dir = run.saved_to
    assert (live_dir / "tasks.csv").read_bytes() == (tmp_path / "unpaced" / "tasks.csv").read_bytes()
    assert (live_dir / "tasks.csv").read_text() == tasks_csv(unpaced.records)
    a = json.loads((live_dir / "summary.json").read_text())
    b = unpaced.summary
    timing = {"wall_s", "planner_time_s", "scheduler", "live", "speed", "commands"}
    assert {k: v for k, v in a.items() if k not in timing} == {k: v for k, v in b.items() if k not in timing}
    assert a["scheduler"] == "override(darts)" and a["overrides"] == 0
    assert json.loads((live_dir / "overrides.json").read_text()) == []


def test_publishing_coalesces_so_a_client_that_never_reads_holds_one_message_per_topic():
    hub = Hub()
    loop = asyncio.new_event_loop()
    th = threading.Thread(target=loop.run_forever, daemon=True)
    th.start()
    asyncio.run_coroutine_threadsafe(asyncio.sleep(0), loop).result(5)
    loop.call_soon_threadsafe(hub.attach_loop, loop)
    conn = asyncio.run_coroutine_threadsafe(_connect(hub), loop).result(5)  # nothing ever drains its queue
    run = LiveRun(hub, SimConfig(scheduler="darts", tasks=10, seed=1), TokenGuard(TOKEN), speed=200)
    run.install().start()
    try:
        time.sleep(1.0)
        assert run.ticks >= 8 and run.sim.t > 100
        depth = asyncio.run_coroutine_threadsafe(_depth(conn), loop).result(5)
        assert depth <= len(STATE_TOPICS)
        assert conn.dropped >= 5 * len(STATE_TOPICS)  # older states were replaced, not queued
        texts = [json.loads(t) for t, _ in list(conn.queue)]
        assert sorted(m["topic"] for m in texts) == sorted(f"/mrsched/{n}" for n in STATE_TOPICS)
    finally:
        run.stop()
        loop.call_soon_threadsafe(loop.stop)
        th.join(5)


async def _connect(hub: Hub):
    conn = hub.connect()
    for name in STATE_TOPICS:
        await hub.receive(conn, encode({"op": "subscribe", "topic": f"/mrsched/{name}"}))
    return conn


async def _depth(conn) -> int:
    return len(conn.queue)


def test_speed_and_rate_are_checked():
    assert check_speed("20") == 20.0
    for bad in (0, -1, "fast", float("nan"), 1e6):
        with pytest.raises(InputError):
            check_speed(bad)
    with pytest.raises(InputError):
        LiveRun(Hub(), SimConfig(tasks=5), TokenGuard(TOKEN), rate_hz=0)


def test_study_mode_keeps_the_true_demand_off_the_wire_and_bad_runs_fail_early():
    hub = Hub()
    guard = TokenGuard(TOKEN)
    shown = LiveRun(hub, SimConfig(scheduler="darts", tasks=5), guard).messages()["scheduler"]
    assert shown["true_p"] == [0.3, 0.1, 0.05, 0.05, 0.5] and shown["hidden"] is False
    assert len(shown["estimates"]) == 5 and sorted(shown["kappa"]) == [0, 1, 2, 3, 4]
    hidden = LiveRun(Hub(), SimConfig(scheduler="darts", tasks=5), guard, hide_truth=True).messages()["scheduler"]
    assert hidden["true_p"] == [] and hidden["hidden"] is True
    assert "0.3" not in json.dumps(hidden)
    with pytest.raises(InputError, match="scheduler"):
        host_live_run(Hub(), guard, scheduler="nope", tasks=5)
    with pytest.raises(InputError, match="speed"):
        host_live_run(Hub(), guard, tasks=5, speed=0)
