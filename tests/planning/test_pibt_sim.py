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


from hypothesis import HealthCheck, assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from mrsched.errors import InputError  # noqa: E402


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                 HealthCheck.filter_too_much])
@given(st.sampled_from(["random-32-32-20", "room-32-32-4", "warehouse-10-20-10-2-1", "maze-32-32-2"]),
       st.integers(8, 40), st.integers(1, 4), st.integers(1, 3), st.integers(0, 1000),
       st.sampled_from(["pibt", "wecbs:window=6:h=3"]))
def test_generated_instances_run_to_the_end(movingai, name, robots, k, m, seed, planner):
    """On hypothesis-chosen generated scenarios every planned step is validated (by the planner) and the
    simulator's invariants hold; every task completes."""
    try:
        sc = _scenario(movingai, name, robots, k, m, seed)
    except InputError:
        sc = None  # the generator refused (a small map): that refusal is tested in tests/world
    assume(sc is not None)
    _sim, res = _run(sc, planner, 30, seed=seed)
    assert res.summary["tasks_done"] == 30 and res.summary["collisions"] == 0


def test_pibt_under_the_kinematic_model_plans_a_driving_robot_from_the_cell_it_enters():
    """Planned every step, a robot that takes more than a step per cell used to be planned from the cell it left
    and backed out of the one it entered: twice the grid's Σ completion. Planned from the cell it enters
    (``PlanRequest.moving_into``), the kinematic run costs only the slower drive (grid: 49 s travel per task)."""
    from mrsched.world.builtin import load_scenario

    def run(model: str):
        sim = Simulation(SimConfig(scenario=load_scenario("paper", {"execution.model": model}), planner="pibt",
                                   tasks=60, seed=0))
        return sim, sim.run().summary

    _, grid = run("grid")
    sim, kin = run("kinematic")
    assert kin["tasks_done"] == 60 and sim.executor.min_distance >= 2 * sim.executor.params.radius_m
    assert kin["completion_s"] < 1.35 * grid["completion_s"]
    assert kin["mean_travel_s"] < 2.0 * grid["mean_travel_s"]
