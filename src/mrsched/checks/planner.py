"""``check_planner``: the lifelong-planner contract, runnable against anyone's planner (as Gymnasium's env checker).

The contract (docs/writing-a-planner.md): ``plan(req)`` returns a :class:`~mrsched.planning.lifelong.PlanResult`
whose ``status`` is a :class:`~mrsched.types.Status`; every robot in ``req.changed`` gets a path (a coordinated
planner: every robot in ``req.starts``) that starts where the robot stands, moves to a 4-neighbour or waits, and
never enters an obstacle; a coordinated planner's joint plan is conflict-free (the validator decides); ``solved``
means every such robot reaches its goal; an unreachable goal is never ``solved``; the request is not modified;
the same request gives the same result (on the same planner object and on a fresh one).
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass

from mrsched.planning.conflicts import validate
from mrsched.planning.lifelong import LifelongPlanner, PlanRequest, PlanResult
from mrsched.planning.lowlevel import astar
from mrsched.planning.space import AgentSpace, Domain
from mrsched.types import Status
from mrsched.world.grid import Grid


class PlannerContractError(AssertionError):
    """A planner broke its contract; the message lists every broken rule, one per line."""


@dataclass(frozen=True)
class _Case:
    name: str
    rows: tuple[str, ...]
    starts: dict[int, tuple[int, int]]  # robot -> (x, y)
    goals: dict[int, tuple[int, int]]
    obstacles: tuple[tuple[int, int], ...] = ()
    changed: tuple[int, ...] | None = None  # None: every robot
    solvable: bool = True


CASES = (
    _Case("cross", (".....", ".....", ".....", ".....", "....."),
          {0: (0, 2), 1: (4, 2), 2: (2, 0)}, {0: (4, 2), 1: (0, 2), 2: (2, 4)}),
    _Case("swap-in-corridor-with-pocket", ("....", "@.@@"), {0: (0, 0), 1: (3, 0)}, {0: (3, 0), 1: (0, 0)}),
    _Case("stationary-robot", ("....", "....", "...."), {0: (0, 1), 1: (3, 1)}, {0: (3, 1), 1: (0, 1)},
          obstacles=((1, 1),)),
    _Case("already-at-goal", ("...", "..."), {0: (1, 0), 1: (0, 1)}, {0: (1, 0), 1: (2, 1)}),
    _Case("one-robot-changed", (".....", "....."), {0: (0, 0), 1: (4, 1)}, {0: (4, 0), 1: (0, 1)}, changed=(0,)),
    _Case("unreachable-goal", ("..@..", "..@.."), {0: (0, 0), 1: (4, 1)}, {0: (4, 0), 1: (3, 1)}, solvable=False),
)


def _request(case: _Case, grid: Grid) -> PlanRequest:
    cell = lambda xy: grid.cell(xy[1], xy[0])  # noqa: E731 - (x, y) -> flat cell
    starts = {r: cell(xy) for r, xy in case.starts.items()}
    goals = {r: cell(xy) for r, xy in case.goals.items()}
    changed = set(case.changed) if case.changed is not None else set(starts)
    # robots whose goal did not change keep a shortest path planned earlier (it may conflict with the new ones)
    dom = Domain(grid)
    current = {r: astar(AgentSpace(dom, starts[r], goals[r])).path or [starts[r]] for r in starts if r not in changed}
    return PlanRequest(grid=grid, t=0, starts=starts, goals=goals, changed=changed, current=current,
                       obstacles=frozenset(cell(xy) for xy in case.obstacles))


def _key(res: PlanResult) -> tuple:
    return (res.status, tuple(sorted((r, tuple(p)) for r, p in res.paths.items())), res.fallback)


def _check_result(case: _Case, req: PlanRequest, res: object, coordinated: bool) -> list[str]:
    if not isinstance(res, PlanResult):
        return [f"plan() returned {type(res).__name__}, not PlanResult"]
    out: list[str] = []
    if not isinstance(res.status, Status):
        out.append(f"status {res.status!r} is not a mrsched.types.Status")
    need = set(req.starts) if coordinated else set(req.changed)
    missing = sorted(need - set(res.paths))
    if missing:
        out.append(f"no path for robots {missing}" + (" (a coordinated planner returns every robot)"
                                                      if coordinated else ""))
    extra = sorted(set(res.paths) - set(req.starts))
    if extra:
        out.append(f"paths for robots {extra} that are not in the request")
    grid = req.grid
    for r, p in sorted(res.paths.items()):
        if r not in req.starts:
            continue
        if not p or p[0] != req.starts[r]:
            out.append(f"robot {r}: path does not start at its cell {grid.xy(req.starts[r])}")
            continue
        errs = validate(grid, [req.starts[r]], None, [p], req.obstacles)
        out.extend(f"robot {r}: {e}" for e in errs[:1])
    if out:
        return out
    if coordinated:
        joint = {r: res.paths[r] for r in req.starts}
        out.extend(f"joint plan: {e}" for e in validate(grid, req.starts, None, joint, req.obstacles)[:3])
    if res.status is Status.SOLVED:
        off = sorted(r for r in need if res.paths[r][-1] != req.goals[r])
        if off:
            out.append(f"status solved, but robots {off} do not end at their goals")
        if not case.solvable:
            out.append("status solved on an instance whose goal is unreachable")
    return out


def check_planner(planner: LifelongPlanner | str | Callable[[], LifelongPlanner]) -> list[str]:
    """Run the planner contract against ``planner``: an instance, a registered name, or a zero-argument factory
    (a class) used to build fresh instances for the determinism check.

    Returns the names of the cases passed; raises :class:`PlannerContractError` listing every broken rule.
    """
    from mrsched.planning import make_planner

    if isinstance(planner, str):
        name = planner
        factory: Callable[[], LifelongPlanner] | None = lambda: make_planner(name)  # noqa: E731
    elif isinstance(planner, LifelongPlanner):
        factory = None
    elif callable(planner):
        factory = planner
    else:
        raise PlannerContractError(f"{planner!r} is not a planner, a planner name or a factory")
    obj = factory() if factory is not None else planner
    problems: list[str] = []
    if not isinstance(obj, LifelongPlanner):
        raise PlannerContractError(f"{type(obj).__name__} does not subclass mrsched.planning.LifelongPlanner")
    if not isinstance(getattr(obj, "name", None), str) or not obj.name:
        problems.append("the planner has no name (a non-empty str class attribute)")
    coordinated = getattr(obj, "coordinated", None)
    if not isinstance(coordinated, bool):
        problems.append(f"'coordinated' must be a bool, got {coordinated!r}")
        coordinated = True
    passed: list[str] = []
    for case in CASES:
        grid = Grid.from_lines(list(case.rows))
        req = _request(case, grid)
        before = copy.deepcopy((req.starts, req.goals, req.changed, req.current, req.obstacles))
        try:
            res = obj.plan(req)
        except Exception as e:  # noqa: BLE001 - the contract says plan() returns a status, it does not raise
            problems.append(f"{case.name}: plan() raised {type(e).__name__}: {e}")
            continue
        found = [f"{case.name}: {m}" for m in _check_result(case, req, res, coordinated)]
        if copy.deepcopy((req.starts, req.goals, req.changed, req.current, req.obstacles)) != before:
            found.append(f"{case.name}: plan() modified the request")
        if not found:
            again = obj.plan(_request(case, grid))
            if _key(again) != _key(res):
                found.append(f"{case.name}: the same request twice gave different results")
            if factory is not None:
                fresh = factory().plan(_request(case, grid))
                if _key(fresh) != _key(res):
                    found.append(f"{case.name}: a fresh planner gave a different result than a used one")
        problems.extend(found)
        if not found:
            passed.append(case.name)
    if problems:
        raise PlannerContractError("planner contract broken:\n" + "\n".join(problems))
    return passed
