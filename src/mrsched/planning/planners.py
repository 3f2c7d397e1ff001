"""Lifelong planners the simulator calls (docs/design.md §3): independent A*, CBS and ECBS with a safe fallback.

``astar`` plans each robot with new goals alone (conflicts are resolved by the simulator at execution);
``cbs``/``ecbs`` return a conflict-free joint plan for all moving robots. When the per-call deadline or node
budget runs out, the coordinated planners fall back to prioritized planning with a reservation table
(:func:`prioritized_fallback`), which is conflict-free by construction and checked by the validator.
"""

from __future__ import annotations

import logging
from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from mrsched.planning.cbs import MAPFResult, conflict_search
from mrsched.planning.conflicts import validate
from mrsched.planning.lifelong import LifelongPlanner, PlanRequest, PlanResult
from mrsched.planning.lowlevel import SearchResult, astar
from mrsched.planning.repair import Reservations
from mrsched.planning.repair import repair as repair_waiting
from mrsched.planning.space import INF, AgentSpace, Constraints, Domain
from mrsched.registry import Options, configure, option
from mrsched.types import Cell, Deadline, Status
from mrsched.world.grid import Grid

log = logging.getLogger(__name__)

REPLAN = ("auto", "all", "changed")  # ConflictBasedPlanner(replan=...): when a call plans incrementally
TIME_LIMIT_DOC = "wall-clock safety limit per call, seconds (the budgets, not the clock, end a search)"


@dataclass(frozen=True)
class AStarOptions(Options):
    """Options of ``astar``."""

    time_limit_s: float = option(10.0, TIME_LIMIT_DOC, gt=0)
    max_expansions: int = option(200_000, "low-level expansions per robot and call; a robot that runs out waits",
                                 ge=1)


@dataclass(frozen=True)
class CBSPlannerOptions(Options):
    """Options of lifelong ``cbs``."""

    time_limit_s: float = option(10.0, TIME_LIMIT_DOC, gt=0)
    max_nodes: int = option(50_000, "high-level nodes per call before the prioritized fallback", ge=1)
    max_expansions: int = option(500_000, "low-level expansions per call before the prioritized fallback", ge=1)
    search_share: float = option(0.75, "share of the call's deadline the joint search may use", gt=0, le=1)
    replan: str = option("auto", "when a call plans incrementally: auto (runs with delays or faults), all "
                         "(never), changed (always)", choices=REPLAN)
    repair: bool = option(False, "incremental calls: when a robot is left without a route, re-plan it and the "
                          "robots in its way jointly against the other paths before the joint search of everyone")
    repair_rounds: int = option(3, "repair: searches per call, each with a group grown by the robots in the way",
                                ge=1)
    repair_group: int = option(32, "repair: the largest group of robots searched jointly", ge=1)
    repair_nodes: int = option(1000, "repair: high-level nodes per search", ge=1)
    repair_expansions: int = option(100_000, "repair: low-level expansions per search", ge=1)


@dataclass(frozen=True)
class ECBSPlannerOptions(CBSPlannerOptions):
    """Options of lifelong ``ecbs``."""

    w: float = option(1.5, "suboptimality bound: each call's plan costs at most w times the optimum", ge=1)


class _DomainCache:
    """Reuses distance tables across calls while the grid and the obstacle set are unchanged.

    A new obstacle set's domain (on the native engine) takes over the previous domain's tables of the goals it is
    asked for where the change of obstacles between the two is provably local (``adopt_tables`` in
    ``native/lifelong.cpp``: value for value the table its own search would make); the others it searches.
    """

    ADOPT_MAX_CHANGES = 256  # obstacle cells added plus removed beyond which the previous tables are not repaired

    def __init__(self, size: int = 4) -> None:
        self._cache: OrderedDict[tuple[int, frozenset[int]], Domain] = OrderedDict()
        self._size = size
        self._base: Domain | None = None  # the grid without obstacles, which a new obstacle set's domain patches
        self._last: Domain | None = None  # the domain returned last: the one a new domain's tables come from
        self.adopted = 0  # distance tables repaired from the previous domain
        self.left = 0  # tables whose repair was not local (the new domain searches them)

    def get(self, grid: Grid, obstacles: frozenset[int], goals: Iterable[Cell] = ()) -> Domain:
        key = (id(grid), obstacles)
        dom = self._cache.get(key)
        if dom is None or dom.grid is not grid:
            if self._base is None or self._base.grid is not grid:
                self._base = Domain(grid)
            dom = Domain(grid, obstacles, base=self._base)
            self._adopt(dom, goals)
            self._cache[key] = dom
            if len(self._cache) > self._size:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        self._last = dom
        return dom

    def _adopt(self, dom: Domain, goals: Iterable[Cell]) -> None:
        last, nat = self._last, dom.backend.native
        if (nat is None or last is None or last.grid is not dom.grid or last._twin is None
                or last.backend is not dom.backend):
            return
        added, removed = dom.obstacles - last.obstacles, last.obstacles - dom.obstacles
        if len(added) + len(removed) > self.ADOPT_MAX_CHANGES:
            return
        got, left = nat.module.adopt_tables(nat.twin(dom), last._twin, sorted(set(goals)), sorted(added),
                                            sorted(removed))
        self.adopted += got
        self.left += left


class AStarPlanner(LifelongPlanner):
    """Each robot with a new goal plans alone with space-time A* on the grid minus stationary robots."""

    name = "astar"
    coordinated = False

    def __init__(self, options: AStarOptions | None = None, **changes: Any) -> None:
        self.options = opts = configure(AStarOptions, options, changes)
        self.time_limit_s = opts.time_limit_s
        self.max_expansions = opts.max_expansions
        self._domains = _DomainCache()
        self.calls = 0
        self.budget_hits = 0  # calls in which some robot's search ran out of its budget or the deadline

    def plan(self, req: PlanRequest) -> PlanResult:
        dom = self._domains.get(req.grid, frozenset(req.obstacles), (req.goals[r] for r in req.changed))
        deadline = req.deadline if req.deadline.seconds is not None else Deadline(self.time_limit_s)
        paths: dict[int, list[int]] = {}
        status = Status.SOLVED
        expanded = 0
        self.calls += 1
        hit = False
        for r in sorted(req.changed):
            res = astar(AgentSpace(dom, req.starts[r], req.goals[r]), None, self.max_expansions, deadline)
            expanded += res.expanded
            if res.path is None:
                log.debug("astar: robot %d cannot reach its goal now (%s); it waits", r, res.status.value)
                paths[r] = [req.starts[r]]
                hit = hit or res.status.limited
                if status is Status.SOLVED:
                    status = res.status
            else:
                paths[r] = res.path
        self.budget_hits += hit
        return PlanResult(paths=paths, status=status, fallback=False, expanded=expanded)


def prioritized_fallback(
    dom: Domain,
    starts: dict[int, Cell],
    goals: dict[int, Cell],
    keep: dict[int, list[Cell]],
    deadline: Deadline | None = None,
    max_expansions: int = 100_000,
    protect_waiting: bool = True,
    counts: dict[str, int] | None = None,
) -> tuple[dict[int, list[Cell]], list[int]]:
    """Prioritized planning (Silver 2005) with a reservation table; conflict-free by construction.

    ``keep`` are still-valid paths (mutually conflict-free, avoiding every other robot's start); they are
    reserved first. The others are planned one at a time with space-time A* against the reservations, and
    each avoids, for all time, the start cells of the robots not planned yet, so a robot that cannot be
    routed can wait where it is without being run into. Passes repeat while some robot gets routed.
    Returns the paths and the robots left waiting in place. ``protect_waiting=False`` is plain one-shot
    prioritized planning (agents in the order given, one pass; a later agent may be unroutable). ``counts``, if
    given, accumulates ``low_level_expanded`` and ``searches`` (the single-agent A* calls).
    """
    n = dom.n
    paths: dict[int, list[Cell]] = dict(keep)
    todo = [r for r in starts if r not in paths]
    if protect_waiting:
        todo.sort(key=lambda r: dom.distance(starts[r], goals[r]))
    nat = dom.backend.native
    if nat is not None:  # the same passes natively (lifelong.cpp), over a table it keeps, never copied per search
        found, routed, expanded, searches = nat.prioritized(dom, list(keep.values()), [starts[r] for r in todo],
                                                            [goals[r] for r in todo], protect_waiting,
                                                            max_expansions, deadline)
        if counts is not None and searches:
            counts["low_level_expanded"] = counts.get("low_level_expanded", 0) + expanded
            counts["searches"] = counts.get("searches", 0) + searches
        for i in routed:
            paths[todo[i]] = found[i]
        waiting = [r for i, r in enumerate(todo) if not found[i]]
        for r in waiting:
            paths[r] = [starts[r]]
        return paths, waiting
    # The reservation table keeps the times an AgentSpace derives from it (its goal_min_t and t_static) up to date
    # instead of their being recomputed from the whole sets for every search.
    table = Reservations(n)
    vertex, edge, hold, cell_latest = table.vertex, table.edge, table.hold, table.cell_latest
    for p in keep.values():
        table.add(p)
    progress = True
    while todo and progress:
        progress = False
        for r in list(todo):
            blocked = dict(hold)
            if protect_waiting:
                for o in todo:
                    if o != r:
                        blocked[starts[o]] = 0
            cons = Constraints(vertex, edge, blocked)  # type: ignore[arg-type]
            g = goals[r]
            gmin = INF if g in blocked else int(cell_latest[g]) + 1
            cons.assume_times(n, g, gmin, max(table.latest, max(blocked.values(), default=0)) + 1)
            res = SearchResult(Status.TIMEOUT, None, -1, 0, 0)
            if deadline is None or not deadline.expired():
                res = astar(AgentSpace(dom, starts[r], goals[r], cons), None, max_expansions, deadline)
                if counts is not None:
                    counts["low_level_expanded"] = counts.get("low_level_expanded", 0) + res.expanded
                    counts["searches"] = counts.get("searches", 0) + 1
            if res.path is not None:
                paths[r] = res.path
                table.add(res.path)
                todo.remove(r)
                progress = protect_waiting
    for r in todo:
        paths[r] = [starts[r]]
    return paths, todo


class ConflictBasedPlanner(LifelongPlanner):
    """Lifelong CBS (``w=None``) or ECBS(w): a conflict-free joint plan for every moving robot.

    Each call re-plans all moving robots from where they stand within a deterministic budget (``max_nodes``
    high-level nodes, ``max_expansions`` low-level expansions) and a share of the wall-clock safety deadline
    (``search_share``); if the search does not finish, :func:`prioritized_fallback` keeps the still-valid
    ``current`` paths and routes the others, and the result says ``fallback=True``. The budget, not the clock,
    is meant to end a search, so the same seed gives the same run on a busy or a quiet machine.

    ``replan`` says when a call plans incrementally instead (Hönig et al. 2019's persistent execution): ``"all"``
    never, ``"changed"`` always, ``"auto"`` (default) in runs with delays or faults. Then the moving robots whose
    ``current`` paths are still valid keep them, and only the others (new goals, paths through a broken robot or
    a blocked cell, paths that no longer fit together) are planned, one at a time against the kept ones
    (:func:`prioritized_fallback`'s insertion); only when one of them cannot be routed does the joint search run.
    Under delays the joint plan's timing slips at every step anyway, and a joint search that proves optimality
    can be very expensive: two robots leaving side by side across the open floor, whose shortest routes cross
    in many equivalent ways, exhaust the whole budget (docs/results/faults/README.md). Fault-free runs keep
    the joint search at every call. A joint search that failed on a budget is not repeated for the same
    starts, goals and obstacles: the next call goes straight to the fallback.

    ``repair=True`` (off by default) puts a bounded repair (:func:`mrsched.planning.repair.repair`) between the
    failed insertion and the joint search of everyone: the robots left without a route and the robots whose paths
    are in their way are re-planned together by the same search (ECBS(w) or CBS), against every other robot's path.
    At 200 busy robots on warehouse-20-40-10-2-1 the joint searches it replaces ran out of their expansion budget
    in 16 of 16 calls; the repair solved each with a group of 2–11 robots (docs/results/scale-closed-ecbs/).
    """

    name = "cbs"
    coordinated = True
    Options: type[CBSPlannerOptions] = CBSPlannerOptions

    def __init__(self, options: CBSPlannerOptions | None = None, **changes: Any) -> None:
        self.options = opts = configure(self.Options, options, changes)
        self.replan = opts.replan
        self.time_limit_s = opts.time_limit_s
        self.w: float | None = getattr(opts, "w", None)  # None: CBS (optimal per call)
        self.max_nodes = opts.max_nodes
        self.max_expansions = opts.max_expansions
        self.search_share = opts.search_share
        self.repair, self.repair_rounds, self.repair_group = opts.repair, opts.repair_rounds, opts.repair_group
        self.repair_nodes, self.repair_expansions = opts.repair_nodes, opts.repair_expansions
        self._domains = _DomainCache()
        self.last_result: MAPFResult | None = None
        self._failed: tuple | None = None  # the last situation a joint search failed on (within its budget)
        self.calls = 0
        self.budget_hits = 0  # calls that fell back because a budget or the deadline ended the search
        #: fallbacks by what ended the joint search: a :class:`Status` value (``expansion_budget``, ``node_budget``,
        #: ``timeout``, ``infeasible``, ``memory``) or ``invalid`` (a joint plan the validator refused)
        self.fallback_reasons: dict[str, int] = {}
        self.repairs = 0  # incremental calls that left a robot without a route and ran the repair
        self.repaired = 0  # of those, the calls the repair solved
        self.repair_robots = 0  # robots in the groups of the solved repairs
        #: failed repairs by what ended the last search (a :class:`Status` value), or ``group`` when the robots in
        #: the way were more than ``repair_group`` before any search
        self.repair_failures: dict[str, int] = {}

    def incremental(self, uncertain: bool) -> bool:
        return self.replan == "changed" or (self.replan == "auto" and uncertain)

    def plan(self, req: PlanRequest) -> PlanResult:
        self.calls += 1
        deadline = req.deadline if req.deadline.seconds is not None else Deadline(self.time_limit_s)
        if deadline.seconds is not None and deadline.seconds > self.time_limit_s:
            deadline = Deadline(self.time_limit_s)
        dom = self._domains.get(req.grid, frozenset(req.obstacles), req.goals.values())
        spent = 0
        if req.keep_valid:
            inserted, spent = self._insert(req, dom, deadline)
            if inserted is not None:
                return inserted
        robots = sorted(req.starts)
        starts = [req.starts[r] for r in robots]
        goals = [req.goals[r] for r in robots]
        situation = (id(req.grid), tuple(starts), tuple(goals), frozenset(req.obstacles))
        if self._failed is not None and self._failed[0] == situation:
            res = self._failed[1]  # the same search would fail the same way: its budget, not the clock, ended it
            expanded = spent
        else:
            search = conflict_search(
                dom, starts, goals, w=self.w, deadline=Deadline(deadline.remaining() * self.search_share),
                max_nodes=self.max_nodes, max_expansions=self.max_expansions,
            )
            res = search.solve()
            expanded = spent + res.low_level_expanded
            if res.status is not Status.SOLVED and res.status is not Status.TIMEOUT:
                self._failed = (situation, res)
        self.last_result = res
        if res.status is Status.SOLVED and res.paths is not None:
            paths = dict(zip(robots, res.paths, strict=True))
            errors = validate(req.grid, req.starts, req.goals, paths, req.obstacles)
            if not errors:
                return PlanResult(paths=paths, status=Status.SOLVED, expanded=expanded,
                                  planned=self._needed(req, dom))
            log.error("%s returned an invalid joint plan (%s); using the fallback", self.name, errors[0])
        log.info("%s: %s after %.3fs (%s); prioritized fallback", self.name, res.status.value,
                 res.runtime_s, res.reason)
        why = res.status.value if res.status is not Status.SOLVED else "invalid"
        self.fallback_reasons[why] = self.fallback_reasons.get(why, 0) + 1
        keep = self._valid_current(req, dom)
        paths, waiting = prioritized_fallback(dom, req.starts, req.goals, keep, deadline)
        errors = validate(req.grid, req.starts, None, paths, req.obstacles)
        if errors:  # cannot happen by construction; stay safe: everyone waits where it is
            log.error("fallback plan invalid (%s); all robots wait", errors[0])
            paths = {r: [req.starts[r]] for r in robots}
        status = res.status if res.status is not Status.SOLVED else Status.TIMEOUT
        self.budget_hits += status.limited
        if waiting:
            log.info("%s fallback: robots %s wait in place", self.name, waiting)
        return PlanResult(paths=paths, status=status, fallback=True, expanded=expanded,
                          planned=self._needed(req, dom))

    def _insert(self, req: PlanRequest, dom: Domain, deadline: Deadline) -> tuple[PlanResult | None, int]:
        """Incremental planning: keep the still-valid ``current`` paths, route the other robots one at a time
        against them. Returns the plan (None when nothing can be kept or a robot is left without a route) and
        the low-level expansions spent."""
        keep = self._valid_current(req, dom)
        if not keep:
            return None, 0
        counts: dict[str, int] = {}
        paths, waiting = prioritized_fallback(dom, req.starts, req.goals, keep, deadline, counts=counts)
        spent = counts.get("low_level_expanded", 0)
        if waiting and self.repair:
            self.repairs += 1
            fix = repair_waiting(dom, req.starts, req.goals, paths, waiting, w=self.w, max_nodes=self.repair_nodes,
                                 max_expansions=self.repair_expansions,
                                 deadline=Deadline(deadline.remaining() * self.search_share),
                                 rounds=self.repair_rounds, max_group=self.repair_group)
            spent += fix.expanded
            if fix.paths is not None:
                self.repaired += 1
                self.repair_robots += len(fix.group)
                paths = {**paths, **fix.paths}
                waiting = []
                keep = {r: p for r, p in keep.items() if r not in fix.paths}
            else:
                why = fix.status.value if fix.searches else "group"
                self.repair_failures[why] = self.repair_failures.get(why, 0) + 1
                log.info("%s: repair of %s failed (%s, group of %d); joint search", self.name, sorted(fix.group),
                         why, len(fix.group))
        if waiting:
            return None, spent
        errors = validate(req.grid, req.starts, req.goals, paths, req.obstacles)
        if errors:  # cannot happen by construction; the joint search takes over
            log.error("%s: incremental plan invalid (%s); joint search", self.name, errors[0])
            return None, spent
        return PlanResult(paths=paths, status=Status.SOLVED, expanded=spent, planned=len(req.starts) - len(keep)), spent

    @classmethod
    def _needed(cls, req: PlanRequest, dom: Domain) -> int:
        """For a joint plan, which re-plans every moving robot: how many needed it (a new goal, or a ``current``
        path that no longer holds, e.g. through a broken robot or a blocked cell)."""
        return len(req.starts) - len(cls._intact(req, dom))

    @staticmethod
    def _candidates(req: PlanRequest) -> dict[int, list[Cell]]:
        """The ``current`` paths of robots without a new goal that run from the robot's cell to its goal, in robot
        order (whether they still hold on the grid is :meth:`_intact`'s test)."""
        out: dict[int, list[Cell]] = {}
        for r in sorted(req.current):
            p = req.current[r]
            if r in req.changed or r not in req.starts or not p or p[0] != req.starts[r] or p[-1] != req.goals[r]:
                continue
            out[r] = p
        return out

    @staticmethod
    def _intact(req: PlanRequest, dom: Domain) -> dict[int, list[Cell]]:
        """The ``current`` paths of robots without a new goal that still hold on their own: from the robot's
        cell to its goal, through free cells, one step at a time."""
        cand: dict[int, list[Cell]] = {}
        free, n, w = np.frombuffer(dom.free_mask(), dtype=np.uint8), dom.n, dom.width
        for r, p in ConflictBasedPlanner._candidates(req).items():
            cells = np.asarray(p, dtype=np.int64)
            if cells.min() < 0 or cells.max() >= n or not free[cells].all():
                continue
            # between free cells of the domain, a step is a neighbour (or a wait) iff it is one of the grid's 4 moves
            d = cells[1:] - cells[:-1]
            side = ((d == 1) | (d == -1)) & (cells[1:] // w == cells[:-1] // w)
            if not ((d == 0) | side | (d == w) | (d == -w)).all():
                continue
            cand[r] = p
        return cand

    @classmethod
    def _valid_current(cls, req: PlanRequest, dom: Domain) -> dict[int, list[Cell]]:
        """The ``current`` paths that can be kept: still valid, mutually conflict-free, clear of new starts.

        In robot order, a path is kept unless it conflicts with a path kept before it (a vertex, a swap, or a
        cell where one of the two rests at the end of its path: :func:`pair_conflicts`' conflicts), looked up in
        a reservation table of the kept paths (:class:`_Kept`) instead of path against path."""
        nat = dom.backend.native
        if nat is not None:  # the same loop natively, _intact's test included (lifelong.cpp)
            cand = cls._candidates(req)
            order = list(cand)
            stand = [c for r, c in req.starts.items() if r not in cand]
            return {order[i]: cand[order[i]] for i in nat.keep_valid(dom, [cand[r] for r in order], stand)}
        cand = cls._intact(req, dom)
        keep: dict[int, list[Cell]] = {}
        while True:
            others = {c for r, c in req.starts.items() if r not in cand}
            keep = {}
            table = _Kept(dom.n)
            for r, p in cand.items():
                if any(c in others for c in p[1:]):
                    continue  # it would run into a robot that may have to wait where it stands
                if table.conflicts(p):
                    continue
                keep[r] = p
                table.add(p)
            if len(keep) == len(cand):
                break
            cand = keep
        return keep


class _Kept:
    """A reservation table of mutually conflict-free paths (each rests at its last cell afterwards): whether a
    new path has a conflict with any of them, as :func:`pair_conflicts` defines one. A path's keys are made
    with numpy, a whole path at a time."""

    __slots__ = ("n", "vertex", "edge", "rest", "latest")

    def __init__(self, n: int) -> None:
        self.n = n
        self.vertex: set[int] = set()  # t * n + cell, for t < len(path)
        self.edge: set[int] = set()  # (t * n + u) * n + v for a move u -> v arriving at t
        self.rest = np.full(n, INF, dtype=np.int64)  # cell -> the time from which a path rests there
        self.latest = np.full(n, -1, dtype=np.int64)  # cell -> the latest time a path is there (t < len(path))

    def add(self, p: list[Cell]) -> None:
        n = self.n
        cells = np.asarray(p, dtype=np.int64)
        ts = np.arange(len(p), dtype=np.int64)
        self.vertex.update((ts * n + cells).tolist())
        np.maximum.at(self.latest, cells, ts)
        moved = np.flatnonzero(cells[1:] != cells[:-1]) + 1
        self.edge.update(((moved * n + cells[moved - 1]) * n + cells[moved]).tolist())
        last = len(p) - 1
        if last < self.rest[p[last]]:
            self.rest[p[last]] = last

    def conflicts(self, p: list[Cell]) -> bool:
        n = self.n
        cells = np.asarray(p, dtype=np.int64)
        ts = np.arange(len(p), dtype=np.int64)
        if not self.vertex.isdisjoint((ts * n + cells).tolist()):
            return True  # the same cell at the same time
        if bool((self.rest[cells] <= ts).any()):
            return True  # a cell where a kept path already rests
        moved = np.flatnonzero(cells[1:] != cells[:-1]) + 1
        if not self.edge.isdisjoint(((moved * n + cells[moved]) * n + cells[moved - 1]).tolist()):
            return True  # a swap
        return bool(self.latest[p[-1]] >= len(p) - 1)  # a kept path passes where this one rests


class CBSPlanner(ConflictBasedPlanner):
    """Lifelong optimal CBS (per call) with the prioritized fallback; it takes no ``w``."""

    name = "cbs"
    Options = CBSPlannerOptions


class ECBSPlanner(ConflictBasedPlanner):
    """Lifelong ECBS(w) (per call, cost <= w * optimal) with the prioritized fallback."""

    name = "ecbs"
    Options = ECBSPlannerOptions
