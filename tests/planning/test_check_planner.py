"""check_planner: built-in planners pass, each broken rule is caught, and docs/writing-a-planner.md runs as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from mrsched import registry
from mrsched.checks import check_planner
from mrsched.checks.planner import CASES, PlannerContractError
from mrsched.errors import InputError
from mrsched.planning import PLANNERS, LifelongPlanner, PlanRequest, PlanResult, make_planner, register_planner
from mrsched.planning.planners import AStarPlanner, CBSPlanner
from mrsched.types import Status

DOC = Path(__file__).resolve().parents[2] / "docs" / "writing-a-planner.md"


@pytest.mark.parametrize("name", ["astar", "cbs", "ecbs"])
def test_built_in_planners_keep_the_contract(name):
    assert check_planner(name) == [c.name for c in CASES]
    assert check_planner(PLANNERS[name]) == [c.name for c in CASES]


class _Straight(LifelongPlanner):
    """Claims a coordinated plan but plans each robot alone (conflicts in 'cross')."""

    name = "straight"

    def plan(self, req: PlanRequest) -> PlanResult:
        return AStarPlanner().plan(PlanRequest(req.grid, req.t, req.starts, req.goals, set(req.starts), {},
                                               req.obstacles))


class _Teleport(LifelongPlanner):
    name = "teleport"
    coordinated = False

    def plan(self, req: PlanRequest) -> PlanResult:
        return PlanResult({r: [req.starts[r], req.goals[r]] for r in req.changed})


class _Liar(CBSPlanner):
    def plan(self, req: PlanRequest) -> PlanResult:
        res = super().plan(req)
        return PlanResult(res.paths, Status.SOLVED)


class _Moody(CBSPlanner):
    calls = 0

    def plan(self, req: PlanRequest) -> PlanResult:
        _Moody.calls += 1
        res = super().plan(req)
        if _Moody.calls % 2 == 0:
            r = min(req.starts)
            res.paths[r] = [req.starts[r]]
        return res


class _Meddler(CBSPlanner):
    def plan(self, req: PlanRequest) -> PlanResult:
        res = super().plan(req)
        req.changed.clear()
        return res


class _Raiser(CBSPlanner):
    def plan(self, req: PlanRequest) -> PlanResult:
        raise RuntimeError("boom")


@pytest.mark.parametrize("planner,msg", [
    (_Straight, "cross: joint plan: vertex conflict"),
    (_Teleport, "jumps from"),
    (_Liar, "unreachable-goal: status solved on an instance whose goal is unreachable"),
    (_Moody(), "the same request twice gave different results"),
    (_Meddler, "plan() modified the request"),
    (_Raiser, "plan() raised RuntimeError: boom"),
    (object(), "is not a planner"),
])
def test_each_broken_rule_is_caught(planner, msg):
    with pytest.raises(PlannerContractError) as e:
        check_planner(planner)
    assert msg in str(e.value)


def test_the_doc_example_runs_registers_and_passes():
    text = DOC.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1
    code = blocks[0]
    assert len(code.strip().splitlines()) < 50
    ns: dict = {}
    try:
        exec(compile(code, str(DOC), "exec"), ns)
        assert check_planner("ordered") == [c.name for c in CASES]
        assert type(make_planner("ordered")).__name__ == "OrderedPlanner"
        assert make_planner("ordered:time_limit_s=5").time_limit_s == 5.0
        with pytest.raises(InputError, match="planner.w: lifelong planner 'ordered' takes no option 'w'"):
            make_planner("ordered", w=1.5)
        with pytest.raises(InputError, match="already registered"):
            register_planner("ordered", ns["OrderedPlanner"])
    finally:
        registry.unregister("planner", "ordered")  # registration stays inside this test
