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
