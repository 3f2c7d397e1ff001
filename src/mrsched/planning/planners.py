"""Lifelong planners the simulator calls (DESIGN.md §3): independent A*, CBS and ECBS with a safe fallback.

``astar`` plans each robot with new goals alone (conflicts are resolved by the simulator at execution);
``cbs``/``ecbs`` return a conflict-free joint plan for all moving robots. When the per-call deadline or node
budget runs out, the coordinated planners fall back to prioritized planning with a reservation table
(:func:`prioritized_fallback`), which is conflict-free by construction and checked by the validator.
"""

from __future__ import annotations

import logging
from collections import OrderedDict

from mrsched.planning.lifelong import LifelongPlanner, PlanRequest, PlanResult
from mrsched.planning.lowlevel import astar
from mrsched.planning.space import AgentSpace, Domain
from mrsched.types import Deadline, Status
from mrsched.world.grid import Grid

log = logging.getLogger(__name__)


class _DomainCache:
    """Reuses distance tables across calls while the grid and the obstacle set are unchanged."""

    def __init__(self, size: int = 4) -> None:
        self._cache: OrderedDict[tuple[int, frozenset[int]], Domain] = OrderedDict()
        self._size = size

    def get(self, grid: Grid, obstacles: frozenset[int]) -> Domain:
        key = (id(grid), obstacles)
        dom = self._cache.get(key)
        if dom is None or dom.grid is not grid:
            dom = Domain(grid, obstacles)
            self._cache[key] = dom
            if len(self._cache) > self._size:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return dom


class AStarPlanner(LifelongPlanner):
    """Each robot with a new goal plans alone with space-time A* on the grid minus stationary robots."""

    name = "astar"
    coordinated = False

    def __init__(self, time_limit_s: float = 1.0, max_expansions: int = 200_000) -> None:
        self.time_limit_s = time_limit_s
        self.max_expansions = max_expansions
        self._domains = _DomainCache()

    def plan(self, req: PlanRequest) -> PlanResult:
        dom = self._domains.get(req.grid, frozenset(req.obstacles))
        deadline = req.deadline if req.deadline.seconds is not None else Deadline(self.time_limit_s)
        paths: dict[int, list[int]] = {}
        status = Status.SOLVED
        expanded = 0
        for r in sorted(req.changed):
            res = astar(AgentSpace(dom, req.starts[r], req.goals[r]), None, self.max_expansions, deadline)
            expanded += res.expanded
            if res.path is None:
                log.debug("astar: robot %d cannot reach its goal now (%s); it waits", r, res.status.value)
                paths[r] = [req.starts[r]]
                if status is Status.SOLVED:
                    status = res.status
            else:
                paths[r] = res.path
        return PlanResult(paths=paths, status=status, fallback=False, expanded=expanded)
