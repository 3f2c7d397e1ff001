"""The demand-aware auction (docs/design.md §4): expected waiting at the drop point, and whom an arrival delays."""

from __future__ import annotations

import pytest

from mrsched.errors import InputError
from mrsched.sim import SimConfig, run
from mrsched.tasks.allocation import (
    Bidder,
    DemandAwareAuction,
    DropLoad,
    SequentialAuction,
    check_allocator,
    expected_wait,
    replay_waits,
)
from mrsched.types import Task

KAPPA = [4, 0, 1, 2, 3]  # Ψ5 first, then Ψ1


def test_expected_wait_replays_algorithm_1():
    load = DropLoad(free_at_s=30.0, queue=((0, 0.0), (4, 20.0)))  # a Ψ1 and a Ψ5 robot already in the bay
    # at 30 the Ψ5 robot goes first (κ), then the Ψ1 robot (30 + 55 = 85), then a new Ψ1 arrival at 40
    assert expected_wait(load, 0, 40.0, KAPPA, 55.0) == pytest.approx(140.0 - 40.0)
    # a new Ψ5 arrival at 40 overtakes the waiting Ψ1 robot
    assert expected_wait(load, 4, 40.0, KAPPA, 55.0) == pytest.approx(85.0 - 40.0)
    # without κ: first come, first served
    assert expected_wait(load, 4, 40.0, None, 55.0) == pytest.approx(140.0 - 40.0)
    waits = replay_waits(load, KAPPA, 55.0)
    assert waits == [(4, 10.0, False), (0, 85.0, False)]


def _demand_auction(arrival_at, counts, load):
    # travel_s: robot r needs arrival_at[r] − 5 − 10 s to its loading cell, 10 s from there to the drop point
    a = DemandAwareAuction(lambda robot, cell, pickup, drop: (arrival_at[robot] - 15, 10), load_time_s=5,
                           service_time_s=55, n_groups=5, drop_load=lambda j: load, kappa=lambda j: KAPPA)
    a.counts = list(counts)
    return a


def test_a_later_robot_wins_when_the_earlier_one_would_block_a_busier_group():
    load = DropLoad(free_at_s=0.0, queue=((4, 20.0),))  # a Ψ5 robot (high demand) reaches D1 at 20 s
    bidders = [Bidder(0, 0, 0.0, 0, 0), Bidder(1, 0, 0.0, 0, 0)]
    task = Task(0, 0.0, 0, 0)  # a Ψ1 task to D1
    arrival = {0: 10, 1: 25}
    plain = SequentialAuction(lambda robot, cell, pickup, drop: (arrival[robot] - 15, 10), 5, 55)
    assert plain.allocate(task, bidders, 0.0)[0] == 0  # robot 0 arrives first
    demand = _demand_auction(arrival, [8, 1, 0, 0, 91], load)  # d̂(Ψ5) ≈ 0.88, d̂(Ψ1) ≈ 0.09
    robot, bid = demand.allocate(task, bidders, 0.0)
    # robot 0 would be served 10–65 and make the Ψ5 robot wait 45 s; robot 1 waits 50 s itself, the Ψ5 robot none
    assert robot == 1
    assert bid == pytest.approx(80.0 + (8 + 1) / (100 + 5) * 50.0)  # its own waiting × d̂(Ψ1)
    assert demand.counts[0] == 9  # the allocation is counted afterwards


def test_with_an_empty_drop_point_it_is_the_auction():
    load = DropLoad(free_at_s=0.0, queue=())
    bidders = [Bidder(0, 0, 0.0, 0, 0), Bidder(1, 0, 0.0, 0, 0)]
    demand = _demand_auction({0: 30, 1: 25}, [1, 1, 1, 1, 1], load)
    assert demand.allocate(Task(0, 0.0, 0, 0), bidders, 0.0) == (1, 80.0)


def test_allocator_names():
    assert check_allocator("Demand") == "demand"
    with pytest.raises(InputError, match="unknown allocator"):
        check_allocator("greedy")
    with pytest.raises(InputError, match="unknown allocator"):
        run(SimConfig(tasks=5, allocator="greedy"))


def test_a_run_with_the_demand_allocator_finishes_every_task():
    res = run(SimConfig(scheduler="darts", tasks=40, seed=1, allocator="demand"))
    assert res.summary["tasks_done"] == 40


def test_bench_grid_takes_the_allocator_for_every_run():
    from mrsched.bench import make_grid

    grid = make_grid(planners="astar", schedulers="fcfs", seeds="0", tasks=5, allocator="demand")
    assert {r.allocator for r in grid.runs()} == {"demand"}
    with pytest.raises(InputError, match="unknown allocator 'greedy'") as e:  # the CLI names it --allocator
        make_grid(planners="astar", schedulers="fcfs", seeds="0", tasks=5, allocator="greedy")
    assert e.value.field == "allocator"
