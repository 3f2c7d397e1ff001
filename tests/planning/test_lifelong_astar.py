"""The independent ``astar`` lifelong planner and the planner registry."""

import pytest

from mrsched.errors import InputError
from mrsched.planning import PLANNERS, PlanRequest, make_planner
from mrsched.types import Status
from mrsched.world.grid import Grid

GRID = Grid.from_lines(["....", ".@@.", "...."])


def test_registry_and_unknown_name():
    assert "astar" in PLANNERS
    with pytest.raises(InputError, match="astar"):
        make_planner("nope")


def test_astar_plans_only_changed_robots_around_obstacles():
    p = make_planner("astar", time_limit_s=1.0)
    assert not p.coordinated
    req = PlanRequest(grid=GRID, t=0, starts={0: 0, 1: 3}, goals={0: 11, 1: 8}, changed={0},
                      current={1: [3]}, obstacles=frozenset({4}))
    res = p.plan(req)
    assert set(res.paths) == {0}
    path = res.paths[0]
    assert path[0] == 0 and path[-1] == 11 and 4 not in path
    assert len(path) - 1 == 5
    assert res.status is Status.SOLVED


def test_astar_unreachable_goal_waits_and_reports():
    p = make_planner("astar")
    req = PlanRequest(grid=GRID, t=0, starts={0: 0}, goals={0: 11}, changed={0}, current={},
                      obstacles=frozenset({1, 4}))
    res = p.plan(req)
    assert res.paths == {0: [0]}
    assert res.status is Status.INFEASIBLE
