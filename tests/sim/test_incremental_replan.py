"""Incremental re-planning under delays and faults (planning/planners.py ``replan``; docs/faults.md): the still-valid
plans are kept and only the others are planned; a failed joint search is not repeated for the same situation;
fault-free runs keep the joint search at every call; a robot whose goal a broken robot cuts off holds."""

from __future__ import annotations

import pytest
from faultkit import make, paper_with

from mrsched.planning.cbs import conflict_search
from mrsched.planning.conflicts import validate
from mrsched.planning.lifelong import PlanRequest
from mrsched.planning.planners import CBSPlanner
from mrsched.planning.space import Domain
from mrsched.types import Status
from mrsched.world.builtin import load_scenario

# A goal-change call from a faulty paper run (cbs, seed 5, t=2141): robot 0 leaves its cell beside robot 2, and the
# optimal joint search for the two of them exhausts a 500k-expansion budget (their shortest routes cross in many
# equivalent ways); robots 1 and 2 have valid plans.
STARTS = [(1, 20), (2, 18), (2, 21)]
GOALS = [(24, 11), (24, 7), (24, 8)]
OBSTACLES = [(1, 2), (3, 27), (5, 27), (7, 27), (9, 27), (13, 0), (15, 0), (17, 0), (17, 27), (19, 0), (19, 27),
             (21, 0), (21, 27), (24, 3), (24, 4), (24, 5), (24, 6)]


GRID = load_scenario("paper").grid


def _request(keep_valid: bool) -> PlanRequest:
    grid = GRID

    def cell(xy):
        return xy[1] * grid.width + xy[0]

    starts = {r: cell(xy) for r, xy in enumerate(STARTS)}
    goals = {r: cell(xy) for r, xy in enumerate(GOALS)}
    obstacles = frozenset(cell(xy) for xy in OBSTACLES)
    pair = conflict_search(Domain(grid, obstacles), [starts[1], starts[2]], [goals[1], goals[2]]).solve()
    assert pair.status is Status.SOLVED
    return PlanRequest(grid=grid, t=0, starts=starts, goals=goals, changed={0},
                       current={1: pair.paths[0], 2: pair.paths[1]}, obstacles=obstacles, keep_valid=keep_valid)


def test_incremental_call_keeps_the_valid_plans_and_inserts_the_new_robot():
    req = _request(keep_valid=True)
    res = CBSPlanner().plan(req)
    assert res.status is Status.SOLVED and not res.fallback
    assert res.paths[1] == req.current[1] and res.paths[2] == req.current[2]
    assert not validate(req.grid, req.starts, req.goals, res.paths, req.obstacles)
    assert res.expanded < 2_000  # one single-robot search against the kept plans


def test_a_failed_joint_search_is_not_repeated_for_the_same_situation():
    planner = CBSPlanner(max_expansions=20_000)
    req = _request(keep_valid=False)
    first = planner.plan(req)
    assert first.fallback and first.status is Status.EXPANSION_BUDGET and first.expanded >= 20_000
    failed = planner.last_result
    again = planner.plan(_request(keep_valid=False))
    assert again.fallback and again.expanded == 0 and planner.last_result is failed
    assert again.paths == first.paths


def test_replan_option_is_checked():
    with pytest.raises(ValueError, match="replan"):
        CBSPlanner(replan="some")
    assert CBSPlanner().incremental(True) and not CBSPlanner().incremental(False)
    assert not CBSPlanner(replan="all").incremental(True) and CBSPlanner(replan="changed").incremental(False)


def _requests(sim):
    seen = []
    plan = sim.planner.plan

    def spy(req):
        seen.append(req.keep_valid)
        return plan(req)

    sim.planner.plan = spy
    return seen


@pytest.mark.parametrize("execution, planner, incremental", [
    (None, "cbs", False), ({"delay_prob": 0.1}, "cbs", True), ({"delay_prob": 0.1}, "cbs:replan=all", False),
    (None, "ecbs:replan=changed", True)])
def test_only_runs_with_delays_or_faults_plan_incrementally(execution, planner, incremental):
    sim = make(paper_with(execution) if execution else load_scenario("paper"), planner=planner, tasks=8, seed=1)
    seen = _requests(sim)
    res = sim.run()
    assert res.summary["tasks_done"] == 8 and res.summary["blocked_moves"] == 0
    assert seen and any(seen) is incremental


def _put(sim, r, cell):
    fl = sim.fleet
    fl.occ[fl.pos[r]] = -1
    fl.pos[r], fl.occ[cell] = cell, r


def test_a_robot_whose_goal_a_broken_robot_cuts_off_holds():
    sim = make(paper_with(faults={"robot_mtbf_s": 10**9, "robot_mttr_s": 1}), planner="cbs", tasks=4, seed=0)
    w = sim.grid.width
    park, door, out = 7, w + 7, w + 2  # parking cell (7, 0), the only cell in front of it (7, 1), and (2, 1)
    a = sim.fleet.parking.index(park)
    b = next(r for r in range(sim.n) if r != a)
    _put(sim, a, out)
    _put(sim, b, door)
    sim.fleet.goal[a] = park  # robot a drives home, and robot b breaks down in front of its parking cell
    sim.inject_fault("robot", b, True)
    assert sim.faults.held(a) and sim.faults.held(b)
    sim.inject_fault("robot", b, False)
    assert not sim.faults.held(a)
