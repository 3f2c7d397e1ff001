"""PIBT: Priority Inheritance with Backtracking (Okumura, Machida, Défago & Tamura, AIJ 2022), docs/design.md §3.

PIBT decides one step for all agents at once. Agents act in priority order; an agent takes the free
neighbouring cell (or its own) nearest its goal, and if a lower-priority agent stands there, that agent
inherits the priority and must move away first; if it cannot, the higher agent backtracks to its next choice.
Swaps are never chosen, vertex conflicts cannot arise, and following and rotations of three or more are
allowed, as in the simulator's move model. Priorities rise with the time since an agent last got a goal.

Memory: one distance table per goal cell (int32, computed lazily with a C breadth-first search, shared by
every planner on the same grid, the least recently used dropped beyond a memory budget), and a handful of flat
per-cell lists allocated once per grid; a step touches only the cells of the agents and their neighbours.

Engines: :func:`pibt_solve` (and :func:`mrsched.planning.lacam.lacam_solve`) run on the default planning backend
or the one given (``backend=``); the native one (src/mrsched/planning/native/pibt.cpp) is a port of
:class:`PIBTCore` and the solvers that returns identical plans and counters (the same seeded tie-breaks), with its
own per-goal tables (2 bytes a free cell, shared per grid). The code here is the reference.
"""

from __future__ import annotations

import random
import sys
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from mrsched.planning import engine
from mrsched.planning.cbs import MAPFResult
from mrsched.planning.conflicts import validate
from mrsched.planning.lifelong import LifelongPlanner, PlanRequest, PlanResult
from mrsched.planning.planners import TIME_LIMIT_DOC
from mrsched.registry import Options, configure, option
from mrsched.types import Cell, Deadline, Status
from mrsched.world.grid import DIST_CACHE_BYTES, UNREACHABLE, Grid

DETOUR_RADIUS = 10  # a stalled robot's first detour searches the box of this many cells around it


class DistanceTables:
    """BFS distance tables of one grid, one per goal cell, computed on first use and kept (a bounded LRU).

    They are the grid's own tables (:meth:`Grid.dist`), so the simulator and the planners share one copy.
    """

    def __init__(self, grid: Grid) -> None:
        self.grid = grid
        self._csr = grid.graph()  # the grid's adjacency, for the tables around obstacles
        self._tables: OrderedDict[Cell, memoryview] = OrderedDict()
        self.capacity = max(64, DIST_CACHE_BYTES // (4 * grid.size))  # as many as the grid itself keeps

    def __call__(self, goal: Cell) -> memoryview:
        """Distance from every cell to ``goal`` (``UNREACHABLE`` where there is no way), indexable by cell.

        The least recently used views beyond ``capacity`` are dropped (a table in use stays alive)."""
        tables = self._tables
        t = tables.get(goal)
        if t is None:
            t = tables[goal] = memoryview(self.grid.dist(goal))
            if len(tables) > self.capacity:
                tables.popitem(last=False)
        else:
            tables.move_to_end(goal)
        return t

    def __len__(self) -> int:
        return len(self._tables)

    def around(self, goal: Cell, obstacles: frozenset[Cell] | set[Cell], here: Cell,
               radius: int | None = DETOUR_RADIUS) -> memoryview | None:
        """A table to ``goal`` that treats ``obstacles`` as walls (not cached), or ``None`` if they box ``here`` in.

        With a ``radius``, local, not a full-map search: inside the box of ``radius`` cells around ``here``, the
        distance avoids the obstacles and leaves the box through its exits (a free neighbour outside, costed by the
        shared table); outside the box the shared table stands. A robot follows it out of its pocket and on to the
        goal. With ``radius=None``: the whole map, exact (a compiled BFS on the grid without the obstacles), for a
        pocket wider than the box, whose exits lead back into the jam.
        """
        if radius is None:
            return self._around_all(goal, obstacles, here)
        import heapq

        g = self.grid
        w, h, nbrs = g.width, g.height, g.neighbors
        base = self(goal)
        r0, c0 = divmod(here, w)
        rlo, rhi, clo, chi = max(0, r0 - radius), min(h - 1, r0 + radius), max(0, c0 - radius), min(w - 1, c0 + radius)
        cells = [r * w + c for r in range(rlo, rhi + 1) for c in range(clo, chi + 1)]
        inside = set(cells)
        best: dict[Cell, int] = {}
        heap: list[tuple[int, Cell]] = []
        if goal in inside:
            best[goal] = 0
            heap.append((0, goal))
        for u in cells:
            if u in obstacles or not nbrs[u]:
                continue
            for v in nbrs[u]:
                if v not in inside and v not in obstacles and base[v] != UNREACHABLE:
                    d = base[v] + 1
                    if d < best.get(u, UNREACHABLE):
                        best[u] = d
        heap += [(d, u) for u, d in best.items() if u != goal]
        heapq.heapify(heap)
        while heap:
            d, u = heapq.heappop(heap)
            if d > best[u]:
                continue
            for v in nbrs[u]:
                if v in inside and v not in obstacles and d + 1 < best.get(v, UNREACHABLE):
                    best[v] = d + 1
                    heapq.heappush(heap, (d + 1, v))
        if here not in best:
            return None
        table = np.array(base, dtype=np.int32)
        table[cells] = UNREACHABLE
        if best:
            table[list(best)] = list(best.values())
        return memoryview(table)

    def _around_all(self, goal: Cell, obstacles: frozenset[Cell] | set[Cell], here: Cell) -> memoryview | None:
        """The whole-map table to ``goal`` with ``obstacles`` as walls (``here`` and ``goal`` kept open)."""
        from scipy.sparse import diags
        from scipy.sparse.csgraph import shortest_path

        keep = np.ones(self.grid.size)
        keep[list(obstacles)] = 0
        keep[goal] = keep[here] = 1
        m = diags(keep) @ self._csr @ diags(keep)
        d = shortest_path(m, directed=True, unweighted=True, indices=goal)
        if not np.isfinite(d[here]):
            return None
        return memoryview(np.where(np.isinf(d), UNREACHABLE, d).astype(np.int32))


_SHARED: OrderedDict[int, tuple[Grid, DistanceTables]] = OrderedDict()


def distance_tables(grid: Grid) -> DistanceTables:
    """The distance tables of ``grid``, shared by every planner that plans on it (a few grids are kept)."""
    hit = _SHARED.get(id(grid))
    if hit is not None and hit[0] is grid:
        _SHARED.move_to_end(id(grid))
        return hit[1]
    tables = DistanceTables(grid)
    _SHARED[id(grid)] = (grid, tables)
    while len(_SHARED) > 4:
        _SHARED.popitem(last=False)
    return tables


def _tiebreak(agent: int) -> float:
    """A fixed fraction in [0, 1) per agent (Knuth's multiplicative hash): deterministic tie-breaking."""
    return ((agent * 2654435761) % 4294967296) / 4294967296.0


class PIBTCore:
    """One PIBT step over flat per-cell arrays of a grid (allocated once, reset cell by cell)."""

    def __init__(self, grid: Grid, seed: int = 0) -> None:
        self.grid = grid
        self.nbrs = grid.neighbors
        self._rnd = random.Random(seed).random
        size = grid.size
        self.occ_now = [-1] * size
        self.occ_next = [-1] * size
        self.blocked = bytearray(size)
        self.expanded = 0
        self.goals: list[Cell] | None = None
        self._nxt: list[Cell] = []

    def step(self, cur: list[Cell], dist: list[memoryview], order: list[int],
             fixed: dict[int, Cell] | None = None, goals: list[Cell] | None = None) -> list[Cell] | None:
        """Next cells of the agents ``0..n-1`` at ``cur`` (``order`` = priority order, highest first).

        ``fixed`` forces some agents' next cells (LaCAM's constraints); ``None`` if they are inconsistent.
        Cells in ``self.blocked`` are never entered. With ``goals``, agents meeting head-on in a corridor swap
        (LaCAM*'s swap operation); without, this is plain PIBT.
        """
        n = len(cur)
        occ_now, occ_next = self.occ_now, self.occ_next
        nxt = [-1] * n
        self._nxt, self.goals = nxt, goals
        for a in range(n):
            occ_now[cur[a]] = a
        ok = True
        for a, v in (fixed or {}).items():
            b = occ_now[v]
            if occ_next[v] >= 0 or self.blocked[v] or (b >= 0 and b != a and nxt[b] == cur[a]):
                ok = False  # two agents in one cell, a blocked cell, or a swap
                break
            nxt[a] = v
            occ_next[v] = a
        if ok:
            limit = sys.getrecursionlimit()
            if limit < 2 * n + 200:
                sys.setrecursionlimit(2 * n + 200)
            taken = set(fixed.values()) if fixed else ()
            for a in order:
                if nxt[a] < 0 and not self._pibt(a, cur, dist, nxt) and cur[a] in taken:
                    ok = False  # it must stay, but a constrained agent moves into its cell
                    break
        for a in range(n):  # reset the touched cells
            occ_now[cur[a]] = -1
            if nxt[a] >= 0:
                occ_next[nxt[a]] = -1
        return nxt if ok else None

    def _pibt(self, a: int, cur: list[Cell], dist: list[memoryview], nxt: list[Cell]) -> bool:
        self.expanded += 1
        here = cur[a]
        d = dist[a]
        occ_now, occ_next, blocked = self.occ_now, self.occ_next, self.blocked
        # candidates: neighbours and staying, nearest the goal first; free cells before occupied ones
        cands = [here, *self.nbrs[here]]
        rnd = self._rnd
        cands.sort(key=lambda v: d[v] + rnd())  # random tie-breaks (seeded) keep agents out of lockstep
        swap = self._swap_agent(a, cands[0], cur, dist) if self.goals is not None else -1
        if swap >= 0:
            cands.reverse()  # step back and pull the other agent along, to swap where the corridor forks
        for i, v in enumerate(cands):
            k = occ_now[v]
            if occ_next[v] >= 0 or blocked[v] or (k >= 0 and k != a and nxt[k] == here):
                continue  # taken, blocked, or a swap (with the agent that pushes us, among others)
            occ_next[v] = a
            nxt[a] = v
            if k >= 0 and k != a and nxt[k] < 0 and not self._pibt(k, cur, dist, nxt):
                continue  # k stays at v (it reserved v itself); try the next cell
            if i == 0 and swap >= 0 and nxt[swap] < 0 and occ_next[here] < 0:
                nxt[swap] = here
                occ_next[here] = swap
            return True
        nxt[a] = here
        occ_next[here] = a
        return False

    # --- the swap operation of LaCAM* (Okumura, IJCAI 2023): two agents meeting head-on in a corridor ------
    def _open_nbrs(self, v: Cell, prev: Cell) -> tuple[int, Cell]:
        """Neighbours of ``v`` one could step aside into: not ``prev``, not blocked, not a dead end holding an
        agent on its goal. Returns their number and one of them."""
        n, other = 0, -1
        goals, occ_now, blocked = self.goals, self.occ_now, self.blocked
        for u in self.nbrs[v]:
            if u == prev or blocked[u]:
                continue
            b = occ_now[u]
            if b >= 0 and goals is not None and goals[b] == u and self._degree(u) == 1:
                continue
            n += 1
            other = u
        return n, other

    def _degree(self, v: Cell) -> int:
        return sum(1 for u in self.nbrs[v] if not self.blocked[u])

    def _swap_required(self, pusher: int, puller: int, v_pusher: Cell, v_puller: Cell,
                       dist: list[memoryview]) -> bool:
        dp, dq = dist[pusher], dist[puller]
        steps = 0
        while dp[v_puller] < dp[v_pusher] and steps < 10_000:
            n, other = self._open_nbrs(v_puller, v_pusher)
            if n >= 2:
                return False  # a fork: they can pass there without swapping
            if n <= 0:
                break
            v_pusher, v_puller = v_puller, other
            steps += 1
        return dq[v_pusher] < dq[v_puller] and (dp[v_pusher] == 0 or dp[v_puller] < dp[v_pusher])

    def _swap_possible(self, v_pusher: Cell, v_puller: Cell) -> bool:
        origin = v_pusher
        steps = 0
        while v_puller != origin and steps < 10_000:
            n, other = self._open_nbrs(v_puller, v_pusher)
            if n >= 2:
                return True
            if n <= 0:
                return False
            v_pusher, v_puller = v_puller, other
            steps += 1
        return False

    def _swap_agent(self, a: int, best: Cell, cur: list[Cell], dist: list[memoryview]) -> int:
        """The agent ``a`` should swap with (it steps back and pulls it), or -1."""
        here = cur[a]
        if best == here:
            return -1
        occ_now, nxt = self.occ_now, self._nxt
        b = occ_now[best]
        if b >= 0 and nxt[b] < 0 and self._swap_required(a, b, here, best, dist) and \
                self._swap_possible(best, here):
            return b
        for u in self.nbrs[here]:  # clear the way for an agent behind us
            k = occ_now[u]
            if k < 0 or u == best or self.blocked[u]:
                continue
            if self._swap_required(k, a, here, best, dist) and self._swap_possible(best, here):
                return k
        return -1


@dataclass(frozen=True)
class PIBTOptions(Options):
    """Options of lifelong ``pibt``."""

    time_limit_s: float = option(10.0, TIME_LIMIT_DOC, gt=0)
    patience: int = option(5, "steps without coming closer to its goal before a robot plans around stationary "
                           "robots", ge=1)
    seed: int = option(0, "seed of the fixed per-robot tie-breaking fractions", ge=0)


class PIBTPlanner(LifelongPlanner):
    """Lifelong PIBT: the simulator calls it every step and it returns one step for every moving robot.

    Stationary robots (``req.obstacles``) are blocked cells. A robot's priority is the number of steps since
    its goal last changed, plus a fixed fraction per robot that breaks ties, so a robot that has waited long
    pushes through. The shared distance tables ignore stationary robots, so a robot can sit in a pocket whose
    way out is longer than the table says; one that has not come closer to its goal for ``patience`` steps gets
    its own table around the stationary robots near it (a local search, DistanceTables.around) until its goal
    changes (a second stall towards one goal searches the whole map).
    Each step's plan is checked by the validator. Never falls back.
    """

    name = "pibt"
    coordinated = True
    replan_every = 1

    def __init__(self, options: PIBTOptions | None = None, **changes: Any) -> None:
        self.options = opts = configure(PIBTOptions, options, changes)
        self.time_limit_s = opts.time_limit_s
        self.patience = opts.patience
        self.seed = opts.seed
        self._best: dict[int, int] = {}
        self._stall: dict[int, int] = {}
        self._detour: dict[int, memoryview] = {}
        self._reach: dict[int, int] = {}  # detours towards the current goal: the second searches the whole map
        self.detours = 0
        self._grid: Grid | None = None
        self._core: PIBTCore | None = None
        self._tables: DistanceTables | None = None
        self._since: dict[int, int] = {}
        self._goal: dict[int, Cell] = {}
        self._stepper = None  # the native twin of the core (engine.NativeBackend.pibt_stepper), per grid

    def plan(self, req: PlanRequest) -> PlanResult:
        g = req.grid
        if self._grid is not g:
            self._grid, self._core, self._tables = g, PIBTCore(g, self.seed), distance_tables(g)
            self._detour.clear()
            self._reach.clear()
            nat = engine.default().native  # the engine is fixed per grid: the draws of one core only
            self._stepper = nat.pibt_stepper(g, self.seed) if nat is not None and 0 <= self.seed < 2**63 else None
        core, tables = self._core, self._tables
        assert core is not None and tables is not None
        robots = sorted(req.starts)
        # A robot driving between two cells (req.moving_into) takes its step from the cell it is entering.
        starts = {r: req.moving_into.get(r, c) for r, c in req.starts.items()}
        cur = [starts[r] for r in robots]
        since, last, best, stall, detour, reach = (self._since, self._goal, self._best, self._stall, self._detour,
                                                   self._reach)
        dist = []
        for r in robots:
            goal, here = req.goals[r], starts[r]
            if last.get(r) != goal:
                last[r] = goal
                since[r] = 0
                best[r] = UNREACHABLE
                stall[r] = 0
                detour.pop(r, None)
                reach.pop(r, None)
            else:
                since[r] += 1
            table = detour.get(r) or tables(goal)
            d = table[here]
            if d < best[r]:
                best[r], stall[r] = d, 0
            else:
                stall[r] += 1
                if stall[r] >= self.patience:  # stuck behind stationary robots: plan around them
                    # the box around it first; stalled again towards the same goal, the pocket is wider than the
                    # box (its exits lead back into the jam): the whole map
                    k = reach.get(r, 0)
                    reach[r] = k + 1
                    around = tables.around(goal, req.obstacles, here, radius=DETOUR_RADIUS if k == 0 else None)
                    if around is not None:
                        detour[r] = table = around
                        self.detours += 1
                    best[r], stall[r] = table[here], 0
            dist.append(table)
        order = sorted(range(len(robots)), key=lambda i: -(since[robots[i]] + _tiebreak(robots[i])))
        goals = [req.goals[r] for r in robots]
        stepper = self._stepper
        if stepper is not None:  # the same step compiled (tests/planning/test_engines.py)
            e0 = stepper.expanded
            nxt = stepper.step(cur, dist, order, goals, list(req.obstacles))
            expanded = stepper.expanded - e0
        else:
            blocked = core.blocked
            for c in req.obstacles:
                blocked[c] = 1
            e0 = core.expanded
            try:
                nxt = core.step(cur, dist, order, goals=goals)
            finally:
                for c in req.obstacles:
                    blocked[c] = 0
            expanded = core.expanded - e0
        assert nxt is not None
        paths = {r: [cur[i], nxt[i]] for i, r in enumerate(robots)}
        errors = validate(g, starts, None, paths, req.obstacles)
        if errors:  # cannot happen by construction; stay safe: everyone waits where it is
            paths = {r: [req.starts[r]] for r in robots}
            return PlanResult(paths=paths, status=Status.TIMEOUT, fallback=True, expanded=expanded)
        for r in req.moving_into.keys() & paths.keys():  # the path starts in the cell the robot is leaving
            p = paths[r]
            paths[r] = [req.starts[r], p[0]] if p[1] == p[0] else [req.starts[r], *p]
        return PlanResult(paths=paths, status=Status.SOLVED, expanded=expanded)


def goal_distances(grid: Grid, starts: list[Cell], goals: list[Cell],
                   t0: float) -> tuple[list[memoryview], MAPFResult | None]:
    """Each agent's distance table to its goal, and an ``infeasible`` result if some goal is out of reach."""
    tables = distance_tables(grid)
    dist = [tables(g) for g in goals]
    for a, start in enumerate(starts):
        if dist[a][start] == UNREACHABLE:
            return dist, MAPFResult(Status.INFEASIBLE, None, reason=f"agent {a}: goal unreachable from its start",
                                    runtime_s=time.perf_counter() - t0)
    return dist, None


def native_result(grid: Grid, starts: list[Cell], goals: list[Cell], out: tuple, t0: float) -> MAPFResult:
    """The :class:`MAPFResult` of a native PIBT or LaCAM run, as the reference builds it."""
    status, paths, lb, high, generated, low, reason = out
    if lb < 0:  # refused before searching (an unreachable goal, a shared cell)
        return MAPFResult(Status.INFEASIBLE, None, reason=reason, runtime_s=time.perf_counter() - t0)
    if paths is None:
        return MAPFResult(Status(status), None, lower_bound=float(lb), runtime_s=time.perf_counter() - t0,
                          high_level_expanded=high, high_level_generated=generated, low_level_expanded=low,
                          reason=reason)
    res = _finish(grid, starts, goals, paths, float(lb), t0, high, low)
    res.high_level_generated = generated
    return res


def pibt_solve(grid: Grid, starts: list[Cell], goals: list[Cell], *, max_steps: int | None = None,
               deadline: Deadline | None = None, backend: str | engine.Backend | None = None) -> MAPFResult:
    """One-shot MAPF by repeated PIBT steps until every agent stands on its goal (incomplete, fast).

    Priorities: steps since the agent last stood on its goal; an agent on its goal drops to its tie-break
    fraction and may be pushed off it (the original one-shot rule). ``backend``: the planning engine (``None``:
    the process default).
    """
    t0 = time.perf_counter()
    n = len(starts)
    max_steps = max_steps if max_steps is not None else 20 * (grid.width + grid.height) + 2 * n
    nat = engine.get(backend).native
    if nat is not None:
        return native_result(grid, starts, goals, nat.pibt_solve(grid, starts, goals, max_steps, deadline), t0)
    dist, refused = goal_distances(grid, starts, goals, t0)
    if refused is not None:
        return refused
    lb = float(sum(dist[a][starts[a]] for a in range(n)))
    core = PIBTCore(grid)
    cur = list(starts)
    paths = [[c] for c in starts]
    elapsed = [0.0] * n
    tie = [_tiebreak(a) for a in range(n)]
    steps = 0
    while any(cur[a] != goals[a] for a in range(n)):
        if steps >= max_steps or (deadline is not None and deadline.expired()):
            timed_out = deadline is not None and deadline.expired()
            return MAPFResult(Status.TIMEOUT if timed_out else Status("node_budget"), None, lower_bound=lb,
                              runtime_s=time.perf_counter() - t0, high_level_expanded=steps,
                              low_level_expanded=core.expanded, reason=f"not all agents at their goals after "
                              f"{steps} PIBT steps (PIBT is incomplete; try lacam)")
        for a in range(n):
            elapsed[a] = 0.0 if cur[a] == goals[a] else elapsed[a] + 1.0
        order = sorted(range(n), key=lambda a: -(elapsed[a] + tie[a]))
        nxt = core.step(cur, dist, order, goals=goals)
        assert nxt is not None
        for a in range(n):
            paths[a].append(nxt[a])
        cur = nxt
        steps += 1
    return _finish(grid, starts, goals, paths, lb, t0, steps, core.expanded)


def _finish(grid: Grid, starts: list[Cell], goals: list[Cell], paths: list[list[Cell]], lb: float, t0: float,
            high: int, low: int) -> MAPFResult:
    """Trim each agent's trailing waits at its goal and report the plan (validated by the caller)."""
    for p in paths:
        while len(p) > 1 and p[-1] == p[-2]:
            p.pop()
    soc = sum(len(p) - 1 for p in paths)
    mk = max((len(p) - 1 for p in paths), default=0)
    return MAPFResult(Status.SOLVED, paths, soc, mk, lb, time.perf_counter() - t0, high_level_expanded=high,
                      low_level_expanded=low)
