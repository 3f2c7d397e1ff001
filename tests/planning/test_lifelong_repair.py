"""The bounded repair of incremental lifelong CBS/ECBS (``repair=True``, planning/repair.py): a robot that the
insertion leaves without a route is re-planned jointly with the robots in its way, against everyone else's path."""

from __future__ import annotations

import random

import numpy as np
import pytest

from mrsched.planning import PlanRequest, make_planner
from mrsched.planning.conflicts import validate
from mrsched.planning.ecbs import ECBS
from mrsched.planning.planners import _DomainCache
from mrsched.planning.repair import Reservations, ReservedECBS, in_the_way, repair
from mrsched.planning.space import INF
from mrsched.types import Deadline, Status
from mrsched.world.grid import Grid

# Row 0 is an aisle; (6, 1) (cell 14) is reached from it only through (6, 0) (cell 6); row 2 is apart.
GRID = Grid.from_lines(["........", "@@@@@@.@", "........"])
K, N, T = 0, 1, 2  # K drives one step to (6, 0) and rests there; N, at (0, 0), gets the goal (6, 1) behind it
STARTS = {K: 7, N: 0, T: 16}
GOALS = {K: 6, N: 14, T: 19}
CURRENT = {K: [7, 6], T: [16, 17, 18, 19]}


def _request(obstacles=()):
    return PlanRequest(grid=GRID, t=0, starts=dict(STARTS), goals=dict(GOALS), changed={N}, current=dict(CURRENT),
                       obstacles=frozenset(obstacles), deadline=Deadline(5.0), keep_valid=True)


@pytest.mark.parametrize("name", ["cbs", "ecbs"])
def test_repair_replans_the_waiting_robot_and_the_one_in_its_way_only(name):
    p = make_planner(name, replan="changed", repair=True)
    res = p.plan(_request())
    assert res.status is Status.SOLVED and not res.fallback
    assert validate(GRID, STARTS, GOALS, res.paths) == []
    assert (p.repairs, p.repaired, p.repair_robots) == (1, 1, 2)
    assert res.paths[T] == CURRENT[T]  # not in the way: kept as it was
    assert res.paths[K] != CURRENT[K]  # K now waits for N to pass
    assert res.planned == 2
    assert p.last_result is None  # no joint search of everyone ran


def test_without_repair_the_waiting_robot_sends_the_call_to_the_joint_search():
    p = make_planner("ecbs", replan="changed")
    res = p.plan(_request())
    assert not res.fallback and p.repairs == 0
    assert p.last_result is not None  # the joint search of every moving robot
    assert validate(GRID, STARTS, GOALS, res.paths) == []


def test_a_robot_walled_in_by_a_stationary_robot_is_not_repaired_and_falls_back():
    # a stationary robot on (6, 0): nobody is in N's way that could move, the group search is infeasible
    starts, goals = {N: 0, T: 16}, {N: 14, T: 19}
    req = PlanRequest(grid=GRID, t=0, starts=starts, goals=goals, changed={N}, current={T: CURRENT[T]},
                      obstacles=frozenset({6}), deadline=Deadline(5.0), keep_valid=True)
    p = make_planner("ecbs", replan="changed", repair=True)
    res = p.plan(req)
    assert (p.repairs, p.repaired) == (1, 0) and p.repair_failures == {"infeasible": 1}
    assert res.fallback and p.fallback_reasons == {"infeasible": 1}
    assert validate(GRID, starts, None, res.paths, obstacles=[6]) == []


def test_in_the_way_names_the_paths_that_cross_the_free_route():
    dom = _DomainCache().get(GRID, frozenset())
    way, spent = in_the_way(dom, N, STARTS[N], GOALS[N], {K: CURRENT[K], T: CURRENT[T], N: [0]}, 10_000)
    assert way == {K} and spent > 0


def test_a_reserved_search_never_conflicts_with_the_reservations():
    dom = _DomainCache().get(GRID, frozenset())
    fixed = {T: [20, 21, 22, 23]}  # T drives right along row 2 and rests at (7, 2)
    starts, goals = [14, 16], [21, 18]  # robot 10 drops from (6, 1) to (5, 2): its free route swaps with T
    free = ECBS(dom, starts, goals, w=1.0).solve()
    assert validate(GRID, {T: 20, 10: 14}, {T: 23, 10: 21}, {**fixed, 10: free.paths[0]}) != []
    res = ReservedECBS(dom, starts, goals, Reservations(dom.n, fixed.values()), w=1.0, max_nodes=1000,
                       max_expansions=100_000).solve()
    assert res.status is Status.SOLVED and res.stats["high_level"] == "python"
    paths = {**fixed, 10: res.paths[0], 11: res.paths[1]}
    assert validate(GRID, {T: 20, 10: 14, 11: 16}, {T: 23, 10: 21, 11: 18}, paths) == []
    assert len(res.paths[0]) - 1 == 4  # it waits until T has passed (6, 2), then drops in behind it


def test_a_repair_out_of_budget_gives_up_after_one_search_when_nobody_new_is_in_the_way():
    dom = _DomainCache().get(GRID, frozenset())
    paths = {K: CURRENT[K], T: CURRENT[T], N: [STARTS[N]]}
    fix = repair(dom, STARTS, GOALS, paths, [N], w=1.5, max_nodes=1, max_expansions=100_000,
                 deadline=Deadline(5.0))
    assert fix.paths is None and fix.status is Status.NODE_BUDGET
    assert fix.group == [K, N] and fix.searches == 1
    # in the planner the call then goes to the joint search of everyone, which solves it
    p = make_planner("ecbs", replan="changed", repair=True, repair_nodes=1)
    res = p.plan(_request())
    assert (p.repairs, p.repaired) == (1, 0) and p.last_result is not None
    assert p.repair_failures == {"node_budget": 1}
    assert not res.fallback and validate(GRID, STARTS, GOALS, res.paths) == []


def _random_instance(rng: random.Random):
    """A 7 x 6 grid with walls, 6 robots at distinct starts with distinct goals, a joint ECBS plan of them, and
    two of them given new goals: every robot's path is the plan's, the two re-goaled robots' a one-cell wait."""
    while True:
        free = np.array([[rng.random() >= 0.15 for _ in range(7)] for _ in range(6)])
        grid = Grid(free)
        dom = _DomainCache().get(grid, frozenset())
        cells = [c for c in range(grid.width * grid.height) if free.flat[c]]
        if len(cells) < 20:
            continue
        picks = rng.sample(cells, 14)
        starts, goals, fresh = picks[:6], picks[6:12], picks[12:]
        if any(dom.distance(s, g) >= INF for s, g in zip(starts, goals, strict=True)):
            continue
        plan = ECBS(dom, starts, goals, w=1.5, max_nodes=500, max_expansions=50_000).solve()
        if plan.paths is None:
            continue
        moved = rng.sample(range(6), 2)
        new_goals = {r: (fresh[moved.index(r)] if r in moved else goals[r]) for r in range(6)}
        if any(dom.distance(starts[r], new_goals[r]) >= INF for r in moved):
            continue
        paths = {r: ([starts[r]] if r in moved else plan.paths[r]) for r in range(6)}
        return grid, dom, dict(enumerate(starts)), new_goals, paths, sorted(moved)


@pytest.mark.parametrize("seed", range(40))
def test_whatever_the_repair_returns_is_conflict_free_with_the_reserved_paths(seed):
    grid, dom, starts, goals, paths, waiting = _random_instance(random.Random(seed))
    for w in (None, 1.5):
        fix = repair(dom, starts, goals, paths, waiting, w=w, max_nodes=200, max_expansions=50_000,
                     deadline=Deadline(10.0))
        if fix.paths is None:
            continue
        assert set(waiting) <= set(fix.group) == set(fix.paths)
        joint = {**paths, **fix.paths}
        assert validate(grid, starts, goals, joint) == [], (seed, w, fix.group)
        kept = [r for r in paths if r not in fix.paths]
        assert all(joint[r] is paths[r] for r in kept)
