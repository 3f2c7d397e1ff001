"""Each robot's planned path: ``RobotView.plan`` in the frozen view, and ``nav_msgs/Path`` topics over rosbridge."""

from __future__ import annotations

import time
from itertools import pairwise

from mrsched.live.rosview import remaining_plans
from mrsched.sim import SimConfig, Simulation


def _steps_ok(grid, cells) -> bool:
    """Consecutive cells are equal or 4-neighbours."""
    return all(b == a or b in grid.neighbors[a] for a, b in pairwise(cells))


def test_view_plan_starts_at_the_cell_and_is_what_the_robot_then_does():
    """The view's plan starts at the robot's cell, moves by 4-neighbours, and the robot's next cell is on it."""
    sim = Simulation(SimConfig(tasks=20, seed=1))
    grid = sim.scenario.grid
    moving_seen = 0
    for _ in range(400):
        v = sim.view()
        for rv in v.robots:
            assert rv.plan and rv.plan[0] == rv.cell
            assert _steps_ok(grid, rv.plan)
            moving_seen += len(rv.plan) > 1
        before = {rv.id: rv.plan for rv in v.robots}
        if not sim.step():
            break
        for rv in sim.view().robots:
            assert rv.cell in before[rv.id] or rv.cell in grid.neighbors[before[rv.id][0]]
    assert moving_seen > 100
    assert remaining_plans(sim.view()) == [rv.plan for rv in sim.view().robots]


def test_each_robot_path_is_a_typed_nav_msgs_path_over_rosbridge():
    """``/mrsched/ros/robots/M<i>/path`` is listed with nav_msgs/Path's definition; each message starts at the
    robot's cell (the ``poses`` message of the same second) and follows its plan (the ``plans`` message)."""
    from mrsched.live.app import LiveRun
    from mrsched.live.rosview import attach_ros_view
    from mrsched.rosbridge.auth import TokenGuard
    from mrsched.rosbridge.client import RosbridgeClient
    from mrsched.rosbridge.hub import Hub
    from mrsched.rosbridge.rosapi import install_rosapi
    from mrsched.rosbridge.server import ServerThread, create_app

    cfg = SimConfig(scheduler="fcfs", tasks=6, seed=3)
    hub = Hub()
    install_rosapi(hub)
    run = LiveRun(hub, cfg, TokenGuard("t"), speed=100)
    attach_ros_view(run, rate_hz=10)
    n = len(run.sim.view().robots)
    grid = run.sim.scenario.grid
    paths: dict[int, list[dict]] = {r: [] for r in range(n)}
    poses: dict[int, dict] = {}
    plans: dict[int, dict] = {}
    app = create_app(hub, on_startup=[lambda: run.install().start()], static_dir=False)
    with ServerThread(app, hub) as srv:
        client = RosbridgeClient(srv.url)
        try:
            listed = client.call("/rosapi/topics_and_raw_types")
            where = {t: i for i, t in enumerate(listed["topics"])}
            for r in range(n):
                i = where[f"/mrsched/ros/robots/M{r + 1}/path"]
                assert listed["types"][i] == "nav_msgs/msg/Path"
                assert "geometry_msgs/PoseStamped[] poses" in listed["typedefs_full_text"][i]
                client.subscribe(f"/mrsched/ros/robots/M{r + 1}/path", lambda m, r=r: paths[r].append(m))
            client.subscribe("/mrsched/ros/poses", lambda m: poses.__setitem__(m["header"]["stamp"]["sec"], m))
            client.subscribe("/mrsched/ros/plans", lambda m: plans.__setitem__(m["header"]["stamp"]["sec"], m))
            assert run.join(90), "the live run finished"
            time.sleep(0.5)
        finally:
            client.close()
            run.stop()

    def cell(p: dict) -> int:
        return grid.cell(int(p["position"]["y"]), int(p["position"]["x"]))

    checked = long_paths = 0
    for r, msgs in paths.items():
        assert msgs, f"no path message for M{r + 1}"
        for m in msgs:
            t = m["header"]["stamp"]["sec"]
            assert set(m) == {"header", "poses"} and m["poses"]
            cells = [cell(ps["pose"]) for ps in m["poses"]]
            assert [ps["header"]["stamp"]["sec"] for ps in m["poses"]] == list(range(t, t + len(cells)))
            assert _steps_ok(grid, cells), f"M{r + 1} at t={t}: a jump in {cells}"
            if t in poses and t in plans:
                assert cells[0] == cell(poses[t]["poses"][r])
                assert [grid.cell(int(p["y"]), int(p["x"])) for p in plans[t]["plans"][r]["cells"]] == cells
                checked += 1
                long_paths += len(cells) > 1
    assert checked >= n and long_paths > 0
