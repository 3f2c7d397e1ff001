"""Windowed ECBS in the manner of Rolling-Horizon Collision Resolution (Li et al., AAAI 2021), docs/design.md §3.

Every ``h`` steps all moving robots are planned together with ECBS(``w``) in which only conflicts within
the first ``window`` steps count: paths run to the goals, but the search stops splitting as soon as the first
``window`` steps are conflict-free, which is far cheaper than a full joint plan. Robots then follow the first
``window`` steps (the simulator calls again after ``h <= window`` steps); ``w`` is the suboptimality bound, as
for ``ecbs`` (RHCR calls the window ``w``; here ``w`` is the bound everywhere). A robot that gets a new goal
between two windows is planned alone against the others' reserved windows (prioritized), so the joint plan
stays conflict-free. The ECBS search is bounded by its node and expansion budgets, which makes a run
deterministic; when they run out the window is planned by prioritized planning with a reservation table (a
fallback, counted).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

from mrsched.planning.conflicts import validate
from mrsched.planning.ecbs import ECBS
from mrsched.planning.highlevel import Node
from mrsched.planning.lifelong import LifelongPlanner, PlanRequest, PlanResult
from mrsched.planning.planners import TIME_LIMIT_DOC, prioritized_fallback
from mrsched.planning.space import AgentSpace, Constraints, Domain
from mrsched.registry import BadOption, Options, configure, option
from mrsched.types import Cell, Deadline, Status

log = logging.getLogger(__name__)


class WindowedECBS(ECBS):
    """ECBS that ignores conflicts after step ``window`` (RHCR's bounded-horizon collision resolution).

    ``blocked`` cells (stationary robots) are barred for all time by a constraint on every agent, so the
    search runs on the obstacle-free domain, whose distance tables (and native twin) are built once per run.
    Both high levels run it: the native one (native/highlevel.cpp) is given the window and the blocked cells
    (:meth:`_native_settings`) and returns the same paths and counts as this reference.
    """

    def __init__(self, *args: object, window: int, blocked: frozenset[Cell] = frozenset(),
                 **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.window = window
        self._base = {c: 0 for c in blocked}

    def native_refusal(self) -> str | None:
        """``None``: the native high level runs windowed ECBS too (told the window and the blocked cells), with or
        without explicit estimation search."""
        return None

    def _native_settings(self) -> dict[str, Any]:
        return {**super()._native_settings(), "window": self.window, "base": sorted(self._base)}

    def _space(self, i: int, cons: Constraints) -> AgentSpace:
        bf = self._base
        if cons.block_from:
            bf = dict(bf)
            for c, t in cons.block_from.items():
                bf[c] = min(t, bf.get(c, t))
        return AgentSpace(self.dom, self.starts[i], self.goals[i],
                          Constraints(cons.vertex, cons.edge, bf, cons.min_arrival))

    def _agent_conflicts(self, i: int, paths: list[list[Cell]]):  # type: ignore[no-untyped-def]
        return [c for c in super()._agent_conflicts(i, paths) if c[3] <= self.window]

    def _root(self) -> Node:
        root = super()._root()
        root.conflicts = [c for c in root.conflicts if c[3] <= self.window]
        return root


class _WindowDomain(Domain):
    """The obstacle-free domain of a run, without the per-call infeasibility precheck.

    The corridor check of :meth:`Domain.precheck` walks a start's whole component, i.e. the whole map, on every
    call; in the simulator starts and goals are distinct by construction, and a goal that cannot be reached shows
    as a failed search (then the fallback plans the window).
    """

    __slots__ = ()

    def precheck(self, starts: list[Cell], goals: list[Cell]) -> str | None:
        return None


def _stationary(obstacles: frozenset[Cell]) -> dict[int, list[Cell]]:
    """Stationary robots as kept one-cell paths under ids no robot has: prioritized planning then holds
    their cells for all time."""
    return {-1 - k: [c] for k, c in enumerate(sorted(obstacles))}


@dataclass(frozen=True)
class WindowedECBSOptions(Options):
    """Options of ``wecbs``."""

    window: int = option(10, "steps of each joint plan in which conflicts count (RHCR's w)", ge=1)
    h: int = option(5, "re-plan period in steps (h <= window)", ge=1)
    w: float = option(1.5, "suboptimality bound of each window's ECBS search", ge=1)
    time_limit_s: float = option(10.0, TIME_LIMIT_DOC, gt=0)
    max_nodes: int = option(200, "high-level nodes per window before the prioritized fallback", ge=1)
    max_expansions: int = option(200_000, "low-level expansions per window before the prioritized fallback", ge=1)

    def check(self) -> None:
        if self.h > self.window:
            raise BadOption("h", f"the re-plan period h={self.h} must not exceed the window ({self.window})")


class WindowedECBSPlanner(LifelongPlanner):
    """``wecbs``: windowed ECBS; options ``window`` (steps), ``h`` (re-plan period, ``h <= window``), ``w``
    (the bound)."""

    name = "wecbs"
    coordinated = True

    def __init__(self, options: WindowedECBSOptions | None = None, **changes: Any) -> None:
        self.options = opts = configure(WindowedECBSOptions, options, changes)
        self.window, self.h, self.w = opts.window, opts.h, opts.w
        self.replan_every = opts.h
        self.time_limit_s = opts.time_limit_s
        self.max_nodes = opts.max_nodes
        self.max_expansions = opts.max_expansions
        self._static: Domain | None = None
        self.windows = 0  # full windowed searches
        self.insertions = 0  # robots planned alone between windows
        self.calls = 0
        self.budget_hits = 0  # windows planned by the fallback because a budget or the deadline ended the search
        #: fallback windows by what ended the search: a :class:`Status` value or ``invalid`` (a refused window)
        self.fallback_reasons: dict[str, int] = {}

    def plan(self, req: PlanRequest) -> PlanResult:
        self.calls += 1
        deadline = req.deadline if req.deadline.seconds is not None else Deadline(self.time_limit_s)
        if self._static is None or self._static.grid is not req.grid:
            self._static = _WindowDomain(req.grid)
        dom = self._static
        keep = self._keep(req)
        if req.t % self.h != 0 and keep:
            return self._insert(req, dom, keep, deadline)
        return self._window(req, dom, deadline)

    def _window(self, req: PlanRequest, dom, deadline: Deadline) -> PlanResult:  # type: ignore[no-untyped-def]
        self.windows += 1
        robots = sorted(req.starts)
        search = WindowedECBS(dom, [req.starts[r] for r in robots], [req.goals[r] for r in robots],
                              window=self.window, blocked=frozenset(req.obstacles), w=self.w,
                              deadline=Deadline(deadline.remaining() * 0.75),
                              max_nodes=self.max_nodes, max_expansions=self.max_expansions)
        res = search.solve()
        if res.status is Status.SOLVED and res.paths is not None:
            paths = {r: p[: self.window + 1] for r, p in zip(robots, res.paths, strict=True)}
            errors = validate(req.grid, req.starts, None, paths, req.obstacles)
            if not errors:
                return PlanResult(paths=paths, status=Status.SOLVED, expanded=res.low_level_expanded)
            log.error("wecbs returned an invalid window (%s); using the fallback", errors[0])
        why = res.status.value if res.status is not Status.SOLVED else "invalid"
        self.fallback_reasons[why] = self.fallback_reasons.get(why, 0) + 1
        paths, waiting = prioritized_fallback(dom, req.starts, req.goals, _stationary(req.obstacles), deadline)
        paths = {r: p[: self.window + 1] for r, p in paths.items() if r >= 0}
        if validate(req.grid, req.starts, None, paths, req.obstacles):
            paths = {r: [req.starts[r]] for r in robots}
        status = res.status if res.status is not Status.SOLVED else Status.TIMEOUT
        self.budget_hits += status.limited
        return PlanResult(paths=paths, status=status, fallback=True, expanded=res.low_level_expanded)

    def _insert(self, req: PlanRequest, dom, keep: dict[int, list[Cell]],  # type: ignore[no-untyped-def]
                deadline: Deadline) -> PlanResult:
        self.insertions += len(req.starts) - len(keep)
        paths, waiting = prioritized_fallback(dom, req.starts, req.goals, {**_stationary(req.obstacles), **keep},
                                              deadline)
        paths = {r: p if r in keep else p[: self.window + 1] for r, p in paths.items() if r >= 0}
        status = Status.SOLVED if not waiting else Status("incomplete")
        return PlanResult(paths=paths, status=status, fallback=False)

    @staticmethod
    def _keep(req: PlanRequest) -> dict[int, list[Cell]]:
        """Remaining window paths of the robots without a new goal, clear of the others' start cells.

        They come from one validated joint plan (or were inserted against it), so they are mutually
        conflict-free; only the start cells of the robots to be planned (which may have to wait) are checked.
        """
        cand = {r: p for r, p in sorted(req.current.items())
                if r not in req.changed and r in req.starts and p and p[0] == req.starts[r]}
        while True:
            others = {c for r, c in req.starts.items() if r not in cand}
            keep: dict[int, list[Cell]] = {}
            for r, p in cand.items():
                if any(c in others for c in p[1:]):
                    continue
                keep[r] = p
            if len(keep) == len(cand):
                return keep
            cand = keep
