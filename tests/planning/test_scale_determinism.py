"""Determinism at scale: 200 robots on a generated warehouse-20-40-10-2-1, the same seed gives the same run."""

from __future__ import annotations

import tomllib

import pytest

from mrsched.sim.config import SimConfig
from mrsched.sim.engine import Simulation
from mrsched.sim.metrics import task_row
from mrsched.world.generate import GenerateRequest, generate_scenario
from mrsched.world.scenario import scenario_from_dict


@pytest.mark.parametrize("planner", ["pibt", "wecbs:window=10:h=5"])
def test_200_robots_same_seed_same_tasks(movingai, planner, planning_engine):
    if planning_engine == "python" and planner.startswith("wecbs"):
        pytest.skip("the pure-Python ECBS at 200 robots is slow; the native engine gives the same plans")
    text = generate_scenario(GenerateRequest(map_file=movingai / "warehouse-20-40-10-2-1.map", robots=200,
                                             pickups=10, drops=10, seed=1))
    sc = scenario_from_dict(tomllib.loads(text))
    runs = []
    for _ in range(2):
        res = Simulation(SimConfig(scenario=sc, planner=planner, scheduler="darts", tasks=40, seed=7)).run()
        assert res.summary["tasks_done"] == 40 and res.summary["collisions"] == 0
        runs.append(([task_row(r) for r in res.records],
                     {k: res.summary[k] for k in ("moves", "planner_calls", "fallbacks") if k in res.summary}))
    assert runs[0] == runs[1]


def test_200_busy_robots_with_the_repair_same_seed_same_run(movingai, planning_engine):
    """The closed loop of docs/results/scale-closed-ecbs (200 busy robots): the first repair comes at t = 38; two
    runs of 45 steps are the same, step for step, repairs and their groups included."""
    if planning_engine == "python":
        pytest.skip("the pure-Python ECBS at 200 robots is slow; the native engine gives the same plans")
    text = generate_scenario(GenerateRequest(map_file=movingai / "warehouse-20-40-10-2-1.map", robots=200,
                                             pickups=10, drops=50, bay=20, service_time_s=5, load_time_s=2, seed=0,
                                             load_by="fleet", arrival="closed"))
    sc = scenario_from_dict(tomllib.loads(text))
    runs = []
    for _ in range(2):
        sim = Simulation(SimConfig(scenario=sc, planner="ecbs:replan=changed:repair=true", scheduler="fcfs",
                                   tasks=4000, seed=0))
        trace = []
        for _ in range(45):
            sim.step()
            trace.append(tuple(sim.fleet.pos))
        p = sim.planner
        c = sim.counters()
        runs.append((trace, c.planner_calls, c.fallbacks, p.repairs, p.repaired, p.repair_robots))
    assert runs[0] == runs[1]
    assert runs[0][3] >= 1 and runs[0][4] == runs[0][3] and runs[0][2] == 0  # the repair ran, solved, no fallback
