"""``Simulation.view()``: a frozen snapshot that agrees with the records, and the scheduler hooks the engine calls."""

from __future__ import annotations

import dataclasses

import pytest

from mrsched.scheduling import make_scheduler
from mrsched.scheduling.base import Scheduler
from mrsched.scheduling.fcfs import FCFSScheduler
from mrsched.sim import SimConfig, Simulation
from mrsched.sim.metrics import RunInfo, summarize
from mrsched.sim.view import RobotState, RunCounters


def test_view_is_frozen_and_a_snapshot():
    sim = Simulation(SimConfig(tasks=5, seed=0))
    v = sim.view()
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.t = 3  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.robots[0].cell = 0  # type: ignore[misc]
    for _ in range(40):
        sim.step()
    assert v.t == 0 and sim.view().t == 40
    assert all(rv.state is RobotState.IDLE for rv in v.robots)


def test_transfers_in_the_view_match_the_records():
    """Every transfer seen in the view starts when its record says; robots in a bay wait at its cells."""
    sim = Simulation(SimConfig(tasks=40, seed=2))
    seen = {}
    while sim.step():
        v = sim.view()
        for d in v.drops:
            if d.serving is not None:
                seen[d.serving.task] = (d.serving.start_s, d.serving.end_s)
            for w in d.waiting:
                assert v.robots[w.robot].cell in d.bay
                assert v.robots[w.robot].state is RobotState.IN_BAY
        for rv in v.robots:
            assert (rv.task >= 0) == (rv.state not in (RobotState.IDLE, RobotState.RETURNING))
    recs = {r.id: r for r in sim.records}
    assert len(seen) == 40
    for k, (start, end) in seen.items():
        assert (start, end) == (recs[k].transfer_start_s, recs[k].transfer_end_s)


def test_robot_state_labels_are_the_wire_names():
    assert [s.label for s in RobotState] == ["idle", "returning", "to_pickup", "loading", "holding", "to_drop",
                                             "in_bay", "serving"]


def test_summary_reports_the_counters_it_is_given():
    sim = Simulation(SimConfig(tasks=10, seed=1))
    res = sim.run()
    c = RunCounters(blocked_moves=7, replans=3, planner_calls=2, planner_time_s=0.12345)
    info = RunInfo(seed=9, planner="p", scheduler="s", scenario="x", sim_time_s=123)
    s = summarize(res.records, c, info, wall_s=1.0)
    assert (s["blocked_moves"], s["replans"], s["planner_calls"], s["planner_time_s"]) == (7, 3, 2, 0.123)
    assert (s["seed"], s["planner"], s["sim_time_s"]) == (9, "p", 123)
    assert res.summary["replans"] == sim.counters().replans > 0


class _Recorder(FCFSScheduler):
    name = "recorder"

    def __init__(self) -> None:
        self.shifts: list[tuple[float, ...]] = []

    def on_demand_shift(self, true_p):
        self.shifts.append(tuple(true_p))


def test_the_engine_tells_the_scheduler_of_a_demand_shift_once():
    from mrsched.world.builtin import SHIFT_P

    rec = _Recorder()
    Simulation(SimConfig(scenario="paper-shift", tasks=120, seed=0), scheduler=rec).run()
    assert rec.shifts == [tuple(SHIFT_P)]
    plain = _Recorder()
    Simulation(SimConfig(tasks=120, seed=0), scheduler=plain).run()
    assert plain.shifts == []


def test_default_hooks():
    s: Scheduler = make_scheduler("fcfs")
    assert s.applied_overrides() == []
    s.on_demand_shift([0.2] * 5)  # a no-op, not an error
