"""Lifelong PIBT in the simulator on generated warehouses: every task done, no collision, one seed one run."""

from __future__ import annotations

import tomllib

from mrsched.sim.config import SimConfig
from mrsched.sim.engine import Simulation
from mrsched.world.generate import GenerateRequest, generate_scenario
from mrsched.world.scenario import scenario_from_dict


def _scenario(movingai, name: str, robots: int, k: int, m: int, seed: int = 0):
    text = generate_scenario(GenerateRequest(map_file=movingai / f"{name}.map", robots=robots, pickups=k, drops=m,
                                             seed=seed))
    return scenario_from_dict(tomllib.loads(text))


def _run(sc, planner: str, tasks: int, seed: int = 0):
    sim = Simulation(SimConfig(scenario=sc, planner=planner, tasks=tasks, seed=seed))
    return sim, sim.run()


def test_pibt_completes_every_task_without_collisions(movingai):
    sc = _scenario(movingai, "warehouse-10-20-10-2-1", 60, 5, 3)
    sim, res = _run(sc, "pibt", 150)
    s = res.summary
    assert s["tasks_done"] == 150 and s["collisions"] == 0
    assert s["blocked_moves"] == 0  # PIBT's steps never ask the executor for a refused move
    assert s["fallbacks"] == 0
    assert s["planner_calls"] > s["sim_time_s"] / 2  # it is asked every step in which a robot moves


def test_pibt_runs_on_a_room_map_with_many_robots(movingai):
    sc = _scenario(movingai, "room-32-32-4", 40, 3, 2, seed=2)
    _sim, res = _run(sc, "pibt", 80)
    assert res.summary["tasks_done"] == 80 and res.summary["collisions"] == 0


def test_pibt_run_is_deterministic(movingai):
    sc = _scenario(movingai, "warehouse-10-20-10-2-1", 80, 5, 3, seed=4)
    a = [(r.id, r.robot, r.transfer_end_s) for r in _run(sc, "pibt", 80, seed=3)[1].records]
    b = [(r.id, r.robot, r.transfer_end_s) for r in _run(sc, "pibt", 80, seed=3)[1].records]
    assert a == b
