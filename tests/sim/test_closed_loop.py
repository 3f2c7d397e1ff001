"""The closed workload (``[task] arrival = "closed"``): a task is released each time one is done, so as many
tasks are in flight as the fleet has robots until the stream runs out; the contents stay the seeded stream."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mrsched.errors import InputError
from mrsched.sim import SimConfig, Simulation
from mrsched.sim.metrics import tasks_csv
from mrsched.tasks.stream import generate_tasks
from mrsched.world.builtin import paper_scenario
from mrsched.world.scenario import scenario_from_dict, scenario_to_dict


def closed_paper():
    return dataclasses.replace(paper_scenario(), arrival="closed")


def in_flight_each_step(sim: Simulation) -> list[tuple[int, int]]:
    """(tasks released and not done, tasks still to release) after every step of the run."""
    seen = []
    while sim.step():
        seen.append((sim.book.next_task - sim.book.done, len(sim.book.tasks) - sim.book.next_task))
    return seen


@pytest.mark.parametrize("planner", ["astar", "pibt"])
def test_tasks_in_flight_equal_the_fleet_until_the_stream_ends(planner):
    sim = Simulation(SimConfig(scenario=closed_paper(), planner=planner, scheduler="darts", tasks=80, seed=3))
    n = sim.n
    seen = in_flight_each_step(sim)
    assert sim.finished and sim.tasks_lost() == 0
    assert seen and all(flight == n for flight, left in seen if left > 0)
    assert any(left == 0 for _, left in seen)  # the tail ran down after the last release
    recs = sim.records
    assert [r.created_s for r in recs] == sorted(r.created_s for r in recs)  # released in stream order
    assert recs[-1].created_s > 0  # later tasks wait for completions: release times follow the run


def test_a_poisson_stream_leaves_robots_idle_where_closed_keeps_them_busy():
    """The check above can fail: the paper's Poisson stream has far fewer tasks in flight than robots."""
    sim = Simulation(SimConfig(scenario=paper_scenario(), planner="astar", scheduler="fcfs", tasks=60, seed=3))
    seen = in_flight_each_step(sim)
    assert min(flight for flight, left in seen if left > 0) < sim.n


def test_the_contents_are_the_seeded_stream_for_every_planner_and_scheduler():
    sc = closed_paper()
    want = [(t.pickup, t.drop) for t in generate_tasks(paper_scenario(), 50, np.random.default_rng(0))]
    assert [(t.pickup, t.drop) for t in generate_tasks(sc, 50, np.random.default_rng(0))] == want
    runs = {}
    for planner, scheduler in (("astar", "fcfs"), ("pibt", "darts")):
        sim = Simulation(SimConfig(scenario=sc, planner=planner, scheduler=scheduler, tasks=50, seed=1))
        sim.run()
        runs[planner] = [(r.pickup, r.drop) for r in sim.records]
        assert sim.finished
    assert runs["astar"] == runs["pibt"]


def test_the_same_seed_writes_the_same_tasks_csv():
    def once() -> str:
        sim = Simulation(SimConfig(scenario=closed_paper(), planner="pibt", scheduler="darts", tasks=60, seed=7))
        return tasks_csv(sim.run().records)

    assert once() == once()


def test_toml_round_trip_and_the_rate_is_optional_when_closed():
    d = scenario_to_dict(closed_paper())
    assert d["task"]["arrival"] == "closed"
    assert scenario_from_dict(d).arrival == "closed"
    del d["task"]["arrival_rate_per_s"]
    assert scenario_from_dict(d).arrival == "closed"
    assert "arrival" not in scenario_to_dict(paper_scenario())["task"]  # the default file is as before


def test_a_bad_arrival_is_one_line_naming_the_field():
    d = scenario_to_dict(paper_scenario())
    d["task"]["arrival"] = "batch"
    with pytest.raises(InputError) as e:
        scenario_from_dict(d, source="w.toml")
    assert "w.toml: task.arrival" in str(e.value) and "'batch'" in str(e.value) and "\n" not in str(e.value)
