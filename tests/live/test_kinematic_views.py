"""Continuous poses downstream of the kinematic executor: trace.parquet's x_m, y_m, theta; the MCAP bag's
PoseArray and TF frames with headings; the console's /mrsched/robots fields; ``plot trajectories`` through the
poses; and a kinematic run's trace and bag byte-identical when the run is repeated."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from mrsched.live.rosview.bag import record_run
from mrsched.sim import SimConfig, Simulation
from mrsched.sim.trace import POSE_COLUMNS, TRACE_COLUMNS, run_traced

CFG = SimConfig(scenario="paper", planner="cbs", scheduler="fcfs", tasks=8, seed=3, executor="kinematic")


def test_the_trace_carries_the_poses_the_executor_had():
    sim = Simulation(CFG)
    result, trace = run_traced(sim)
    assert tuple(trace.columns) == TRACE_COLUMNS + POSE_COLUMNS
    cell_m = sim.executor.params.cell_m
    last = trace[trace["t"] == trace["t"].max()].sort_values("robot")
    assert np.allclose(last[["x_m", "y_m", "theta"]].to_numpy(), np.asarray(sim.executor.poses()))
    off = trace[(np.abs(trace["x_m"] / cell_m - trace["x"]) > 1e-6)
                | (np.abs(trace["y_m"] / cell_m - trace["y"]) > 1e-6)]
    assert len(off) > 0  # robots recorded between cells
    # a robot's centre is never more than one cell from the cell it last arrived in, along one axis
    dx, dy = np.abs(off["x_m"] / cell_m - off["x"]), np.abs(off["y_m"] / cell_m - off["y"])
    assert ((dx < 1 + 1e-9) & (dy < 1 + 1e-9) & ((dx < 1e-9) | (dy < 1e-9))).all()
    assert (trace["theta"].abs() <= math.pi + 1e-12).all()
    grid = run_traced(Simulation(SimConfig(scenario="paper", tasks=4, seed=3)))[1]
    assert tuple(grid.columns) == TRACE_COLUMNS  # the grid's trace is as before


def test_bag_poses_have_continuous_positions_and_headings(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    sim = Simulation(CFG)
    _, trace = run_traced(sim)
    path = tmp_path / "k.mcap"
    record_run(Simulation(CFG), path)
    cell_m = sim.executor.params.cell_m
    by_t = {int(t): g.sort_values("robot") for t, g in trace.groupby("t")}
    seen = 0
    with open(path, "rb") as f:
        for _, _, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/mrsched/ros/poses"]):
            want = by_t[msg.header.stamp.sec]
            got = np.asarray([(p.position.x, p.position.y, 2 * math.atan2(p.orientation.z, p.orientation.w))
                              for p in msg.poses])
            assert np.allclose(got[:, 0], want["x_m"] / cell_m) and np.allclose(got[:, 1], want["y_m"] / cell_m)
            assert np.allclose(np.cos(got[:, 2]), np.cos(want["theta"])) and np.allclose(
                np.sin(got[:, 2]), np.sin(want["theta"]))
            seen += 1
    assert seen == len(by_t)
    frames = 0
    with open(path, "rb") as f:  # the TF frames M1.. in map: the same poses
        for _, _, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/mrsched/ros/tf"]):
            want = by_t[msg.transforms[0].header.stamp.sec]
            assert [tf.child_frame_id for tf in msg.transforms] == [f"M{r + 1}" for r in want["robot"]]
            assert all(tf.header.frame_id == "map" for tf in msg.transforms)
            got = np.asarray([(tf.transform.translation.x, tf.transform.translation.y,
                               2 * math.atan2(tf.transform.rotation.z, tf.transform.rotation.w))
                              for tf in msg.transforms])
            assert np.allclose(got[:, 0], want["x_m"] / cell_m) and np.allclose(got[:, 1], want["y_m"] / cell_m)
            assert np.allclose(np.sin(got[:, 2]), np.sin(want["theta"]))
            frames += 1
    assert frames == len(by_t)
    again = tmp_path / "again.mcap"
    record_run(Simulation(CFG), again)
    assert again.read_bytes() == path.read_bytes()  # a kinematic run's bag is reproducible byte for byte


def test_console_messages_carry_the_pose_and_the_grid_keeps_its_cells():
    from mrsched.live import messages
    from mrsched.live.rosview.mapping import robot_poses

    sim = Simulation(CFG)
    for _ in range(40):
        sim.step()
    view = sim.view()
    poses = robot_poses(sim)
    msg = messages.robots_msg(sim.scenario.grid, view, float(view.t), poses)
    cell_m = sim.executor.params.cell_m
    for r, (x, y, th) in zip(msg["robots"], sim.executor.poses(), strict=True):
        assert r["continuous"] and (r["px"], r["py"], r["theta"]) == pytest.approx((x / cell_m, y / cell_m, th))
    grid = Simulation(SimConfig(scenario="paper", tasks=4, seed=3))
    assert robot_poses(grid) is None
    gm = messages.robots_msg(grid.scenario.grid, grid.view(), 0.0, None)
    assert all(not r["continuous"] and (r["px"], r["py"]) == (r["x"], r["y"]) for r in gm["robots"])


def test_cli_trace_of_a_kinematic_run_repeats_byte_identically_and_plots(tmp_path):
    def mrsched(*args):
        return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True,
                              cwd=tmp_path, timeout=300)

    args = ("run", "--executor", "kinematic", "--planner", "cbs", "--tasks", "6", "--seed", "3", "--trace")
    for name in ("a", "b"):
        p = mrsched(*args, "--out", str(tmp_path / name))
        assert p.returncode == 0, p.stderr
    assert (tmp_path / "a" / "trace.parquet").read_bytes() == (tmp_path / "b" / "trace.parquet").read_bytes()
    p = mrsched("run", "--replay", str(tmp_path / "a"), "--out", str(tmp_path / "r"))
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "r" / "tasks.csv").read_bytes() == (tmp_path / "a" / "tasks.csv").read_bytes()
    p = mrsched("plot", "trajectories", str(tmp_path / "a"), "--gif")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "a" / "trajectories.png").stat().st_size > 0 and (tmp_path / "a" / "trajectories.gif").exists()
