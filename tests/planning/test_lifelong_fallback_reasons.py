"""The lifelong planners count their fallbacks by what ended the search (``fallback_reasons``), and
benchmarks/scale.py reports them as a column."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from mrsched.planning import PlanRequest, make_planner
from mrsched.types import Deadline, Status
from mrsched.world.grid import Grid

GRID = Grid.from_lines(["......", ".@@.@.", "......", ".@.@@.", "......"])  # 6 x 5
STARTS = {0: 0, 1: 5, 2: 24, 3: 29}
GOALS = {0: 29, 1: 24, 2: 5, 3: 0}  # the corners swap: the root has conflicts

_spec = importlib.util.spec_from_file_location("scale", Path(__file__).resolve().parents[2] / "benchmarks" / "scale.py")
scale = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(scale)


def _request(obstacles=()):
    return PlanRequest(grid=GRID, t=0, starts=dict(STARTS), goals=dict(GOALS), changed=set(STARTS), current={},
                       obstacles=frozenset(obstacles), deadline=Deadline(5.0))


def test_each_budget_is_counted_under_its_own_name():
    for name, opts, want in (("cbs", {"max_nodes": 1}, "node_budget"), ("ecbs", {"max_nodes": 1}, "node_budget"),
                             ("ecbs", {"max_expansions": 3}, "expansion_budget")):
        p = make_planner(name, **opts)
        res = p.plan(_request())
        assert res.fallback and res.status.value == want
        assert p.fallback_reasons == {want: 1}, (name, opts)
        p.plan(_request())  # the same situation again: the remembered failure, counted again
        assert p.fallback_reasons == {want: 2}
        assert p.budget_hits == 2


def test_infeasible_is_a_reason_and_a_solved_call_counts_nothing():
    p = make_planner("ecbs")
    res = p.plan(PlanRequest(grid=GRID, t=0, starts={0: 0, 1: 2}, goals={0: 11, 1: 29}, changed={0, 1}, current={},
                             obstacles=frozenset({5, 17}), deadline=Deadline(5.0)))  # cell 11 is walled in
    assert res.status is Status.INFEASIBLE
    assert p.fallback_reasons == {"infeasible": 1}
    q = make_planner("ecbs")
    assert not q.plan(_request()).fallback
    assert q.fallback_reasons == {}


def test_wecbs_counts_its_fallback_windows_by_reason():
    p = make_planner("wecbs", max_nodes=1)
    res = p.plan(_request())
    assert res.fallback and res.status is Status.NODE_BUDGET
    assert p.fallback_reasons == {"node_budget": 1}
    q = make_planner("wecbs", max_expansions=2)
    q.plan(_request())
    assert q.fallback_reasons == {"expansion_budget": 1}


def test_scale_reports_the_reasons_most_frequent_first():
    p = make_planner("ecbs")
    assert scale.fallback_reasons(p) == "-"
    p.fallback_reasons.update(timeout=1, expansion_budget=16, node_budget=1)
    assert scale.fallback_reasons(p) == "expansion_budget=16 node_budget=1 timeout=1"
    assert scale.fallback_reasons(make_planner("astar")) == "n/a"
    assert "fallback_reasons" in scale.CLOSED_COLUMNS and "fallback_reasons" in scale.COLUMNS
