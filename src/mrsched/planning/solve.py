"""One-shot MAPF solvers, registered under kind ``solver`` (``mrsched plan``, the benchmarks), and :func:`solve`.

Each solver declares its options once (a frozen dataclass: the search's own options plus its time limit); the
command line, the errors and the docs' option table (docs/planning.md) read them from the registry.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mrsched import registry
from mrsched.planning.cbs import CBS, CBSOptions, MAPFResult
from mrsched.planning.conflicts import validate
from mrsched.planning.ecbs import ECBS, ECBSOptions
from mrsched.planning.lacam import lacam_solve
from mrsched.planning.pibt import pibt_solve
from mrsched.planning.planners import prioritized_fallback
from mrsched.planning.space import Domain
from mrsched.registry import Options, option
from mrsched.types import Cell, Deadline, Status
from mrsched.world.grid import Grid

LIMIT_DOC = "deadline in seconds (none: no limit)"


@dataclass(frozen=True)
class TimeLimit(Options):
    """Options of a one-shot solver that takes only a deadline."""

    time_limit_s: float | None = option(60.0, LIMIT_DOC, gt=0)


@dataclass(frozen=True)
class PlainOptions(Options):
    """One-shot ``cbs-plain``: only the budgets and a deadline (its switches are fixed off); the one-shot budgets of
    ``cbs`` and ``ecbs`` too, which replace the lifelong ones."""

    max_nodes: int = option(1_000_000, "high-level nodes generated before the search stops (node_budget)", ge=1)
    max_expansions: int = option(200_000_000, "low-level expansions before the search stops (expansion_budget)",
                                 ge=1)
    time_limit_s: float | None = option(60.0, LIMIT_DOC, gt=0)


@dataclass(frozen=True)
class CBSSolverOptions(PlainOptions, CBSOptions):
    """One-shot ``cbs``: CBS's options with the one-shot budgets and a deadline."""


@dataclass(frozen=True)
class ECBSSolverOptions(PlainOptions, ECBSOptions):
    """One-shot ``ecbs``: ECBS's options with the one-shot budgets and a deadline."""


@dataclass(frozen=True)
class LaCAMOptions(Options):
    """One-shot ``lacam``."""

    max_nodes: int = option(1_000_000, "high-level configurations generated before it stops (node_budget)", ge=1)
    time_limit_s: float | None = option(60.0, LIMIT_DOC, gt=0)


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


def _search_options(cls: type, opts: Any) -> Any:
    """The search's own options out of a solver's (its fields minus the deadline)."""
    return cls(**{f.name: getattr(opts, f.name) for f in dataclasses.fields(cls)})


class Solver:
    """A one-shot solver built from its options: ``solver(grid, starts, goals)`` → a validated ``MAPFResult``."""

    def __init__(self, run: Callable[..., MAPFResult], options: Any) -> None:
        self.run = run
        self.options = options

    def __call__(self, grid: Grid, starts: list[Cell], goals: list[Cell]) -> MAPFResult:
        res = self.run(grid, starts, goals, self.options, Deadline(self.options.time_limit_s))
        if res.paths is not None:
            errors = validate(grid, starts, goals, res.paths)
            res.stats["valid"] = not errors
            if errors:
                res.stats["errors"] = errors[:10]
        return res

    @classmethod
    def of(cls, run: Callable[..., MAPFResult]) -> Callable[[Any], Solver]:
        """The registry factory of a solver function ``run(grid, starts, goals, options, deadline)``."""
        return lambda options: cls(run, options)


def _prioritized(grid: Grid, starts: list[Cell], goals: list[Cell], opts: TimeLimit, d: Deadline) -> MAPFResult:
    return prioritized(Domain(grid), starts, goals, d)


def _cbs(grid: Grid, starts: list[Cell], goals: list[Cell], opts: CBSSolverOptions, d: Deadline) -> MAPFResult:
    return CBS(Domain(grid), starts, goals, _search_options(CBSOptions, opts), deadline=d).solve()


def _cbs_plain(grid: Grid, starts: list[Cell], goals: list[Cell], opts: PlainOptions, d: Deadline) -> MAPFResult:
    from mrsched.planning.options import PLAIN

    return CBS(Domain(grid), starts, goals, deadline=d, max_nodes=opts.max_nodes, max_expansions=opts.max_expansions,
               **PLAIN).solve()


def _ecbs(grid: Grid, starts: list[Cell], goals: list[Cell], opts: ECBSSolverOptions, d: Deadline) -> MAPFResult:
    return ECBS(Domain(grid), starts, goals, _search_options(ECBSOptions, opts), deadline=d).solve()


def _pibt(grid: Grid, starts: list[Cell], goals: list[Cell], opts: TimeLimit, d: Deadline) -> MAPFResult:
    return pibt_solve(grid, starts, goals, deadline=d)


def _lacam(grid: Grid, starts: list[Cell], goals: list[Cell], opts: LaCAMOptions, d: Deadline) -> MAPFResult:
    return lacam_solve(grid, starts, goals, deadline=d, max_nodes=opts.max_nodes)


registry.register("solver", "prioritized", Solver.of(_prioritized), TimeLimit,
                  doc="prioritized space-time A* (Silver 2005); incomplete")
registry.register("solver", "cbs", Solver.of(_cbs), CBSSolverOptions, doc="optimal CBS with ICBS and CBSH2-RTC options")
registry.register("solver", "ecbs", Solver.of(_ecbs), ECBSSolverOptions, doc="ECBS(w) with the EECBS options")
registry.register("solver", "cbs-plain", Solver.of(_cbs_plain), PlainOptions,
                  doc="CBS as published (Sharon et al. 2015), the benchmark's baseline")
registry.register("solver", "pibt", Solver.of(_pibt), TimeLimit, doc="PIBT steps until every agent is home")
registry.register("solver", "lacam", Solver.of(_lacam), LaCAMOptions, doc="LaCAM over PIBT configurations")
registry.refuse("solver", "astar", "one-shot prioritized planning is 'prioritized' (astar is mrsched run's "
                "lifelong independent A*)")
registry.refuse("solver", "wecbs", "windowed ECBS is lifelong only (mrsched run --planner wecbs); one-shot: ecbs")

#: The one-shot solvers' names (the registry's, in registration order).
ONE_SHOT = tuple(registry.names("solver"))


def solve(
    grid: Grid,
    starts: list[Cell],
    goals: list[Cell],
    planner: str = "cbs",
    *,
    w: float | None = None,
    time_limit_s: float | None = 60.0,
    max_nodes: int | None = None,
    max_expansions: int | None = None,
    options: dict[str, Any] | None = None,
) -> MAPFResult:
    """Solve one instance with a registered one-shot solver (``prioritized``, ``cbs``, ``ecbs``, ``cbs-plain``,
    ``pibt``, ``lacam``); the paths are validated.

    ``w`` is ECBS's bound (1.5 when not given) and is refused by the others (``OptionError``, a ``ValueError``), as is
    an unknown solver. ``max_nodes``/``max_expansions`` go to the solvers that have such a budget. ``options``
    switch the high-level techniques of ``cbs`` and ``ecbs`` (:data:`mrsched.planning.options.TECHNIQUES`,
    docs/planning-eecbs.md); they are refused for the other solvers.
    """
    e = registry.entry("solver", planner)
    declared = {f.name for f, _ in registry.fields(e.options)} if e.options is not None else set()
    opts = dict(options or {})
    if opts and e.name not in ("cbs", "ecbs"):
        raise registry.OptionError(f"technique options apply to cbs and ecbs only, not {e.name}", kind="solver",
                                   component=e.name, key=next(iter(opts)))
    budgets = {k: v for k, v in (("max_nodes", max_nodes), ("max_expansions", max_expansions)) if k in declared}
    built = registry.options("solver", e.name, opts, {"w": w, **budgets})
    built = dataclasses.replace(built, time_limit_s=time_limit_s)
    return e.factory(built)(grid, starts, goals)
