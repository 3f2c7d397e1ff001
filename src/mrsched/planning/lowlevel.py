"""The one low-level search engine: space-time A* and focal A* over an :class:`AgentSpace`.

A* (Hart, Nilsson & Raphael 1968) in space-time: ``g`` is the time step, so each state ``(cell, t)`` has a
fixed ``g`` and is generated once. States after the last constraint are merged (``t_static``), so the
space is finite and an exhausted search proves the agent infeasible under its constraints.
Focal A* (Pearl & Kim 1982, as used by ECBS, Barer et al. 2014) expands, among open nodes with
``f <= w * f_min``, the one with fewest conflicts with the other agents' paths; it returns ``f_min`` at
termination, a true lower bound on the agent's optimal cost under its constraints.

What a search needs from its space: ``start``, ``goal``, ``h`` (distance table), ``goal_min_t``,
``t_static`` and ``successors`` (the moves its constraints allow); the searches test no constraint themselves.
"""

from __future__ import annotations

from dataclasses import dataclass
from heapq import heappop, heappush
from typing import Any

from mrsched.planning import engine
from mrsched.planning.space import INF, AgentSpace
from mrsched.types import Cell, Deadline, Status

#: The native engine's status codes by number (exported by the extension as ``STATUS_<NAME>``, checked on loading).
STATUS = (Status.SOLVED, Status.INFEASIBLE, Status.EXPANSION_BUDGET, Status.TIMEOUT)


class ConflictTable:
    """Counts how many conflicts a move has with a set of other agents' paths (CAT / focal heuristic)."""

    __slots__ = ("n", "vertex", "edge", "hold")

    def __init__(self, n: int) -> None:
        self.n = n
        self.vertex: dict[int, int] = {}
        self.edge: dict[int, int] = {}
        self.hold: dict[Cell, list[int]] = {}  # cell -> times from which some agent rests there

    def add(self, path: list[Cell], sign: int = 1) -> None:
        """Add (``sign=1``) or remove (``sign=-1``) one agent's path."""
        n = self.n
        vx, ed = self.vertex, self.edge
        last = len(path) - 1
        prev = path[0]
        for t in range(last):
            c = path[t]
            k = t * n + c
            x = vx.get(k, 0) + sign
            if x:
                vx[k] = x
            else:
                del vx[k]  # a table kept across nodes holds only the paths now in it
            if t and c != prev:
                k = (t * n + prev) * n + c
                x = ed.get(k, 0) + sign
                if x:
                    ed[k] = x
                else:
                    del ed[k]
            prev = c
        c = path[last]
        if last and c != prev:
            k = (last * n + prev) * n + c
            x = ed.get(k, 0) + sign
            if x:
                ed[k] = x
            else:
                del ed[k]
        lst = self.hold.setdefault(c, [])
        if sign > 0:
            lst.append(last)
        else:
            lst.remove(last)

    def count(self, u: Cell, v: Cell, t: int) -> int:
        """Conflicts of moving ``u -> v`` arriving at time ``t``."""
        n = self.n
        c = self.vertex.get(t * n + v, 0)
        hl = self.hold.get(v)
        if hl:
            for T in hl:
                if T <= t:
                    c += 1
        if u != v:
            c += self.edge.get((t * n + v) * n + u, 0)
        return c


def conflict_table(n: int, backend: str | engine.Backend | None = None) -> Any:
    """An empty conflict table for ``n`` cells, of ``backend`` (default: the process default; both kinds have
    ``add`` and ``count``, and either kind can be handed to either backend's searches)."""
    nat = engine.get(backend).native
    return nat.conflict_table(n) if nat is not None else ConflictTable(n)


def _native_search(nat: engine.NativeBackend, space: AgentSpace, w: float | None, cat: Any, max_expansions: int,
                   deadline: Deadline | None) -> SearchResult:
    """Run the native twin of :func:`astar` (``w=None``) or :func:`focal_astar` on the same space."""
    st, path, cost, lb, expanded, _bytes = nat.search(space, w, cat, max_expansions, deadline)
    return SearchResult(STATUS[st], path, cost, lb, expanded)


@dataclass
class SearchResult:
    """A low-level result: the path (``None`` unless solved), its cost, a lower bound, and expansions."""

    status: Status
    path: list[Cell] | None
    cost: int
    lb: int
    expanded: int


def _rebuild(parent: dict[int, int], key: int, n: int) -> list[Cell]:
    out = []
    while key >= 0:
        out.append(key % n)
        key = parent[key]
    out.reverse()
    return out


def _trivial_infeasible(space: AgentSpace) -> bool:
    s = space.start
    return space.h[s] >= INF or space.goal_min_t >= INF or space.cons.block_from.get(s, 1) <= 0


def astar(
    space: AgentSpace,
    cat: ConflictTable | None = None,
    max_expansions: int = 1_000_000,
    deadline: Deadline | None = None,
) -> SearchResult:
    """Optimal space-time A*; ties on ``f`` go to fewer conflicts in ``cat`` (if given), then larger ``t``."""
    nat = space.dom.backend.native
    if nat is not None:
        return _native_search(nat, space, None, cat, max_expansions, deadline)
    if _trivial_infeasible(space):
        return SearchResult(Status.INFEASIBLE, None, -1, INF, 0)
    n = space.dom.n
    succ = space.successors
    hd = space.h
    goal = space.goal
    gmin = space.goal_min_t
    ts = space.t_static
    count = cat.count if cat is not None else None
    s = space.start
    h0 = max(hd[s], gmin)
    heap: list[tuple[int, int, int, int]] = [(h0, 0, 0, s)]
    parent: dict[int, int] = {s: -1}
    closed: set[int] = set()
    expanded = 0
    while heap:
        f, conf, negt, c = heappop(heap)
        t = -negt
        ck = (t if t < ts else ts) * n + c
        if ck in closed:
            continue
        if c == goal and t >= gmin:
            return SearchResult(Status.SOLVED, _rebuild(parent, t * n + c, n), t, t, expanded)
        closed.add(ck)
        expanded += 1
        if expanded >= max_expansions:
            return SearchResult(Status.EXPANSION_BUDGET, None, -1, f, expanded)
        if not expanded & 1023 and deadline is not None and deadline.expired():
            return SearchResult(Status.TIMEOUT, None, -1, f, expanded)
        t1 = t + 1
        base = t1 * n
        pkey = t * n + c
        ct1 = (t1 if t1 < ts else ts) * n
        for v in succ(c, t1):
            key = base + v
            if key in parent:
                continue
            hv = hd[v]
            if hv >= INF or ct1 + v in closed:
                continue
            if gmin - t1 > hv:
                hv = gmin - t1
            parent[key] = pkey
            heappush(heap, (t1 + hv, conf + count(c, v, t1) if count else 0, -t1, v))
    return SearchResult(Status.INFEASIBLE, None, -1, INF, expanded)


def focal_astar(
    space: AgentSpace,
    w: float,
    cat: ConflictTable | None = None,
    max_expansions: int = 1_000_000,
    deadline: Deadline | None = None,
) -> SearchResult:
    """Bounded-suboptimal focal A*: cost ``<= w * lb`` where ``lb`` is the minimum ``f`` over OPEN."""
    nat = space.dom.backend.native
    if nat is not None:
        return _native_search(nat, space, w, cat, max_expansions, deadline)
    if _trivial_infeasible(space):
        return SearchResult(Status.INFEASIBLE, None, -1, INF, 0)
    n = space.dom.n
    succ = space.successors
    hd = space.h
    goal = space.goal
    gmin = space.goal_min_t
    ts = space.t_static
    count = cat.count if cat is not None else None
    s = space.start
    f0 = max(hd[s], gmin)
    # OPEN is tracked as counts per f value (f is an int) plus pending buckets of nodes not yet in FOCAL.
    open_count: dict[int, int] = {f0: 1}
    pending: dict[int, list[tuple[int, int, int, int]]] = {}
    focal: list[tuple[int, int, int, int]] = [(0, f0, 0, s)]  # (conflicts, f, -t, cell)
    parent: dict[int, int] = {s: -1}
    closed: dict[int, int] = {}  # merged state -> time it was expanded at
    fmin = f0
    bound = int(w * fmin + 1e-9)
    expanded = 0
    while focal:
        conf, f, negt, c = heappop(focal)
        t = -negt
        if c == goal and t >= gmin:
            return SearchResult(Status.SOLVED, _rebuild(parent, t * n + c, n), t, fmin, expanded)
        open_count[f] -= 1
        ck = (t if t < ts else ts) * n + c
        prev = closed.get(ck)
        if prev is None or t < prev:
            closed[ck] = t
            expanded += 1
            if expanded >= max_expansions:
                return SearchResult(Status.EXPANSION_BUDGET, None, -1, fmin, expanded)
            if not expanded & 1023 and deadline is not None and deadline.expired():
                return SearchResult(Status.TIMEOUT, None, -1, fmin, expanded)
            t1 = t + 1
            base = t1 * n
            pkey = t * n + c
            ct1 = (t1 if t1 < ts else ts) * n
            for v in succ(c, t1):
                key = base + v
                if key in parent:
                    continue
                hv = hd[v]
                if hv >= INF:
                    continue
                pc = closed.get(ct1 + v)
                if pc is not None and pc <= t1:
                    continue
                if gmin - t1 > hv:
                    hv = gmin - t1
                parent[key] = pkey
                f1 = t1 + hv
                entry = (conf + count(c, v, t1) if count else 0, f1, -t1, v)
                open_count[f1] = open_count.get(f1, 0) + 1
                if f1 <= bound:
                    heappush(focal, entry)
                else:
                    pending.setdefault(f1, []).append(entry)
        # Raise f_min past empty f values and move newly admitted buckets into FOCAL.
        if not open_count.get(fmin):
            while open_count and not open_count.get(fmin):
                open_count.pop(fmin, None)
                if not open_count:
                    break
                fmin += 1
            if not open_count:
                break
            new_bound = int(w * fmin + 1e-9)
            for fv in range(bound + 1, new_bound + 1):
                for entry in pending.pop(fv, ()):
                    heappush(focal, entry)
            bound = new_bound
    return SearchResult(Status.INFEASIBLE, None, -1, INF, expanded)
