"""Lifelong CBS/ECBS: conflict-free joint plans, and a conflict-free fallback when the search gives up."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrsched.planning import PlanRequest, make_planner
from mrsched.planning.conflicts import validate
from mrsched.types import Deadline, Status
from mrsched.world.grid import Grid

GRID = Grid.from_lines(["......", ".@@.@.", "......", ".@.@@.", "......"])  # 6 x 5


def _request(starts, goals, changed=None, current=None, obstacles=()):
    return PlanRequest(grid=GRID, t=0, starts=starts, goals=goals,
                       changed=set(starts) if changed is None else changed, current=current or {},
                       obstacles=frozenset(obstacles), deadline=Deadline(1.0))


def test_cbs_and_ecbs_return_conflict_free_plans_for_everyone():
    starts = {0: 0, 1: 5, 2: 24, 3: 29, 4: 12}
    goals = {0: 29, 1: 24, 2: 5, 3: 0, 4: 17}
    for name in ("cbs", "ecbs"):
        p = make_planner(name, time_limit_s=2.0)
        assert p.coordinated
        res = p.plan(_request(starts, goals, obstacles=[14]))
        assert res.status is Status.SOLVED and not res.fallback
        assert set(res.paths) == set(starts)
        assert validate(GRID, starts, goals, res.paths, obstacles=[14]) == []


def test_fallback_is_conflict_free_and_keeps_valid_current_paths():
    starts = {0: 0, 1: 5, 2: 24, 3: 29}
    goals = {0: 29, 1: 24, 2: 5, 3: 0}
    p = make_planner("cbs", max_nodes=1)  # the search gives up at once: the fallback must carry the call
    first = p.plan(_request(starts, goals))
    assert first.fallback and first.status is not Status.SOLVED
    assert validate(GRID, starts, None, first.paths) == []
    # robot 1 gets a new goal; the others keep their current paths if those are still valid
    goals2 = dict(goals)
    goals2[1] = 17
    current = {r: first.paths[r] for r in starts if r != 1 and first.paths[r][-1] == goals[r]}
    res = p.plan(_request(starts, goals2, changed={1}, current=current))
    assert res.fallback
    assert validate(GRID, starts, None, res.paths) == []
    for r, path in current.items():
        assert res.paths[r] == path


def test_unreachable_goal_never_raises_and_waits_safely():
    starts = {0: 0, 1: 2}
    goals = {0: 11, 1: 29}
    for name in ("cbs", "ecbs"):
        res = make_planner(name).plan(_request(starts, goals, obstacles=[5, 17]))  # cell 11 is walled in
        assert res.status is Status.INFEASIBLE and res.fallback
        assert res.paths[0] == [0]
        assert res.paths[1][-1] == 29
        assert validate(GRID, starts, None, res.paths, obstacles=[5, 17]) == []


@st.composite
def requests(draw):
    free = [c for c in range(GRID.size) if GRID.free[c]]
    k = draw(st.integers(1, 8))
    cells = draw(st.permutations(free))
    starts = dict(enumerate(cells[:k]))
    goals = dict(enumerate(draw(st.permutations([c for c in free if c not in cells[k:k + 2]]))[:k]))
    obstacles = [c for c in cells[k:k + 2] if c not in goals.values()] if draw(st.booleans()) else []
    changed = {r for r in starts if draw(st.booleans())} or {0}
    return starts, goals, changed, obstacles


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
          database=None)
@given(requests(), st.sampled_from(["cbs", "ecbs"]), st.sampled_from([1, 5, 50_000]))
def test_joint_plan_is_always_conflict_free(req, name, max_nodes):
    starts, goals, changed, obstacles = req
    p = make_planner(name, time_limit_s=0.5, max_nodes=max_nodes)
    # previous plan: independent shortest paths are not conflict-free, so the planner must vet `current`
    prev = make_planner("astar").plan(_request(starts, goals, obstacles=obstacles)).paths
    current = {r: prev[r] for r in starts if r not in changed}
    res = p.plan(_request(starts, goals, changed=changed, current=current, obstacles=obstacles))
    assert set(res.paths) == set(starts)
    assert validate(GRID, starts, None, res.paths, obstacles=obstacles) == []
    if res.status is Status.SOLVED:
        assert validate(GRID, starts, goals, res.paths, obstacles=obstacles) == []
        assert not res.fallback
