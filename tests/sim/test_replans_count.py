"""``replans`` counts the robots that needed a new route in each planner call: new goals, and the robots whose
plans a fault broke (a forced call after a breakdown has no new goal, yet re-routes robots around it)."""

from __future__ import annotations

import pytest
from faultkit import make, paper_with

from mrsched.planning.cbs import conflict_search
from mrsched.planning.lifelong import PlanRequest
from mrsched.planning.planners import CBSPlanner
from mrsched.planning.space import Domain
from mrsched.types import Status
from mrsched.world.builtin import load_scenario

GRID = load_scenario("paper").grid


def _cell(x: int, y: int) -> int:
    return y * GRID.width + x


def _request(keep_valid: bool, broken: bool) -> PlanRequest:
    """Robots 0 and 1 drive along rows 20 and 18 with a joint plan; no goal is new. With ``broken``, a robot
    breaks down on robot 0's path (its cell becomes an obstacle)."""
    starts = {0: _cell(2, 20), 1: _cell(2, 18)}
    goals = {0: _cell(12, 20), 1: _cell(12, 18)}
    plan = conflict_search(Domain(GRID, frozenset()), [starts[0], starts[1]], [goals[0], goals[1]]).solve()
    assert plan.status is Status.SOLVED
    obstacles = frozenset({_cell(7, 20)}) if broken else frozenset()
    assert not broken or _cell(7, 20) in plan.paths[0]
    return PlanRequest(grid=GRID, t=0, starts=starts, goals=goals, changed=set(),
                       current={0: plan.paths[0], 1: plan.paths[1]}, obstacles=obstacles, keep_valid=keep_valid)


@pytest.mark.parametrize("keep_valid", [True, False])
def test_the_robot_a_breakdown_cuts_off_counts_as_replanned(keep_valid):
    res = CBSPlanner().plan(_request(keep_valid, broken=True))
    assert res.status is Status.SOLVED and _cell(7, 20) not in res.paths[0]
    assert res.planned == 1  # robot 0 re-routed; robot 1's plan still holds
    assert CBSPlanner().plan(_request(keep_valid, broken=False)).planned == 0


def test_summary_replans_count_forced_calls_after_faults():
    sim = make(paper_with(faults={"robot_mtbf_s": 300, "robot_mttr_s": 120}), planner="cbs", tasks=12, seed=1)
    calls = []
    plan = sim.planner.plan

    def spy(req):
        res = plan(req)
        calls.append((len(req.changed), res.planned))
        return res

    sim.planner.plan = spy
    sim.plan_log = []
    res = sim.run()
    assert res.summary["robot_faults"] > 0
    assert res.summary["replans"] == sum(c["replanned"] for c in sim.plan_log)
    assert all(planned >= n for n, planned in calls)
    assert res.summary["replans"] > sum(n for n, _ in calls)  # robots re-routed around a broken one count too
