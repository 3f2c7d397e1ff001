"""One entry point for one-shot MAPF instances (used by the CLI and the benchmark)."""

from __future__ import annotations

import time

from mrsched.planning.cbs import MAPFResult, cbs, ecbs
from mrsched.planning.conflicts import validate
from mrsched.planning.lacam import lacam_solve
from mrsched.planning.pibt import pibt_solve
from mrsched.planning.planners import prioritized_fallback
from mrsched.planning.space import Domain
from mrsched.types import Cell, Deadline, Status
from mrsched.world.grid import Grid

#: One-shot planners. ``prioritized`` is prioritized planning (it was called ``astar`` here, which in lifelong
#: use means independent A*; the old name is refused with a pointer to the new one).
ONE_SHOT = ("prioritized", "cbs", "ecbs", "cbs-plain", "pibt", "lacam")
PLAIN = {"prioritize": False, "bypass": False, "heuristic": False, "target_reasoning": False}


def prioritized(dom: Domain, starts: list[Cell], goals: list[Cell], deadline: Deadline | None = None) -> MAPFResult:
    """Prioritized space-time A* (Silver 2005): agents in order, each avoiding those before it.

    Incomplete: when an agent cannot be routed the status is ``incomplete`` (no proof of infeasibility).
    ``lower_bound`` is the sum of the agents' individual shortest distances.
    """
    t0 = time.perf_counter()
    lb = float(sum(dom.dist(g)[s] for s, g in zip(starts, goals, strict=True))) if starts else 0.0
    reason = dom.precheck(starts, goals)
    if reason is not None:
        return MAPFResult(Status.INFEASIBLE, None, reason=reason, runtime_s=time.perf_counter() - t0)
    counts: dict[str, int] = {}
    paths, waiting = prioritized_fallback(
        dom, dict(enumerate(starts)), dict(enumerate(goals)), {}, deadline, protect_waiting=False, counts=counts
    )
    expanded = counts.get("low_level_expanded", 0)
    searches = counts.get("searches", 0)  # one "high-level" step per agent routed or tried
    rt = time.perf_counter() - t0
    if waiting:
        timed_out = deadline is not None and deadline.expired()
        return MAPFResult(
            Status.TIMEOUT if timed_out else Status.INCOMPLETE, None, lower_bound=lb, runtime_s=rt,
            high_level_expanded=searches, low_level_expanded=expanded,
            reason=f"prioritized planning could not route agents {waiting[:10]} (it is incomplete)",
        )
    plist = [paths[i] for i in range(len(starts))]
    return MAPFResult(
        Status.SOLVED, plist, sum(len(p) - 1 for p in plist), max((len(p) - 1 for p in plist), default=0),
        lb, rt, high_level_expanded=searches, low_level_expanded=expanded,
    )


def solve(
    grid: Grid,
    starts: list[Cell],
    goals: list[Cell],
    planner: str = "cbs",
    *,
    w: float | None = None,
    time_limit_s: float | None = 60.0,
    max_nodes: int = 1_000_000,
    max_expansions: int = 200_000_000,
    options: dict[str, bool] | None = None,
) -> MAPFResult:
    """Solve one instance with ``prioritized``, ``cbs``, ``ecbs``, ``cbs-plain``, ``pibt`` or ``lacam``; validated.

    ``cbs-plain`` is CBS without its improvements (Sharon et al. 2015 as published; CAT tie-breaking kept),
    the baseline the benchmark compares against. ``w`` is ECBS's bound (1.5 when not given) and is refused for
    the other planners (``ValueError``), as is an unknown planner. ``options`` switch the high-level techniques
    of ``cbs`` and ``ecbs`` (:data:`mrsched.planning.options.TECHNIQUES`, docs/planning-eecbs.md); they are
    refused for the other planners.
    """
    if planner not in ONE_SHOT:
        hint = " ('astar' is now 'prioritized')" if planner == "astar" else ""
        raise ValueError(f"unknown one-shot planner {planner!r}{hint}; valid: {', '.join(ONE_SHOT)}")
    if w is not None and planner != "ecbs":
        raise ValueError(f"w applies to ecbs only, not {planner}")
    opts = dict(options or {})
    if opts and planner not in ("cbs", "ecbs"):
        raise ValueError(f"technique options apply to cbs and ecbs only, not {planner}")
    dom = Domain(grid)
    deadline = Deadline(time_limit_s)
    if planner == "pibt":
        res = pibt_solve(grid, starts, goals, deadline=deadline)
    elif planner == "lacam":
        res = lacam_solve(grid, starts, goals, deadline=deadline, max_nodes=max_nodes)
    elif planner == "prioritized":
        res = prioritized(dom, starts, goals, deadline)
    elif planner == "cbs":
        res = cbs(dom, starts, goals, deadline=deadline, max_nodes=max_nodes, max_expansions=max_expansions,
                  **opts)
    elif planner == "cbs-plain":
        res = cbs(dom, starts, goals, deadline=deadline, max_nodes=max_nodes, max_expansions=max_expansions,
                  **PLAIN)
    else:
        res = ecbs(dom, starts, goals, w=1.5 if w is None else w, deadline=deadline, max_nodes=max_nodes,
                   max_expansions=max_expansions, **opts)
    if res.paths is not None:
        errors = validate(grid, starts, goals, res.paths)
        res.stats["valid"] = not errors
        if errors:
            res.stats["errors"] = errors[:10]
    return res
