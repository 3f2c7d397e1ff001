"""Corridor reasoning for CBS (Li, Gange, Harabor, Stuckey, Ma & Koenig, ICAPS 2020, "New techniques for pairwise
symmetry breaking in multi-agent path finding").

Two agents that meet head-on inside a corridor (a chain of ``k`` cells of degree 2 between endpoints ``e1`` and
``e2``) cannot pass each other: one of them goes through first. Plain CBS learns that one time step at a time;
corridor reasoning splits once, on range constraints. With ``a1`` heading for ``e2`` and ``a2`` for ``e1``,
``t_i(e)`` the earliest time agent ``i`` can be at ``e`` under its constraints and ``t'_i(e)`` the same without
using the corridor: either ``a1`` is not at ``e2`` at any time in ``[0, min(t'_1(e2) - 1, t_2(e1) + k)]`` or
``a2`` is not at ``e1`` at any time in ``[0, min(t'_2(e1) - 1, t_1(e2) + k)]``.

Why no solution is lost (both agents start outside the corridor): if ``a1`` were at ``e2`` at some time in its
range, its first arrival there came through the corridor (another way arrives no earlier than ``t'_1(e2)``),
entering at ``e1``; the same for ``a2``. Two agents crossing a chain in opposite directions cannot overlap in
time, so one finishes before the other starts, and the second then arrives ``k + 1`` steps after the first's
earliest arrival — outside its range. The split is used only when both current paths break their constraint,
so each child differs from the node; otherwise the conflict is split as usual.
"""

from __future__ import annotations

from heapq import heappop, heappush

from mrsched.planning.conflicts import EDGE, VERTEX, Conflict
from mrsched.planning.space import INF, AgentSpace, Domain
from mrsched.types import Cell


def corridor(dom: Domain, cell: Cell) -> tuple[list[Cell], Cell, Cell] | None:
    """The corridor through ``cell``: its chain of degree-2 cells and its two endpoints (``None`` if none)."""
    nb = dom.neighbors
    if len(nb[cell]) != 2:
        return None
    sides = []
    for first in nb[cell]:
        prev, cur = cell, first
        side = []
        while len(nb[cur]) == 2:
            if cur == cell:
                return None  # a cycle of degree-2 cells: no endpoints
            side.append(cur)
            prev, cur = cur, (nb[cur][1] if nb[cur][0] == prev else nb[cur][0])
        sides.append((side, cur))
    (side1, e1), (side2, e2) = sides
    if e1 == e2:
        return None
    chain = side1[::-1] + [cell] + side2
    return chain, e1, e2


def _dist_avoiding(dom: Domain, target: Cell, avoid: frozenset[Cell]) -> list[int]:
    """Static distances to ``target`` that do not pass through ``avoid`` (BFS)."""
    table = [INF] * dom.n
    table[target] = 0
    front = [target]
    nb = dom.neighbors
    while front:
        nxt = []
        for c in front:
            d = table[c] + 1
            for v in nb[c]:
                if table[v] == INF and v not in avoid:
                    table[v] = d
                    nxt.append(v)
        front = nxt
    return table


def earliest_arrival(space: AgentSpace, target: Cell, avoid: frozenset[Cell] = frozenset(),
                     h: list[int] | None = None) -> int:
    """The earliest time the agent can be at ``target`` under its constraints, not entering ``avoid`` (or INF).

    Space-time A* towards ``target`` with the static distances ``h`` (avoiding ``avoid``) as its consistent
    heuristic; states after the last constraint are merged, so an exhausted search means unreachable.
    """
    start = space.start
    if start == target:
        return 0
    if h is None:
        h = space.dom.dist(target) if not avoid else _dist_avoiding(space.dom, target, avoid)
    if h[start] >= INF:
        return INF
    n = space.dom.n
    ts = space.t_static
    heap = [(h[start], 0, start)]
    closed: set[int] = set()
    succ = space.successors
    while heap:
        _f, t, c = heappop(heap)
        if c == target:
            return t
        key = (t if t < ts else ts) * n + c
        if key in closed:
            continue
        closed.add(key)
        t1 = t + 1
        for v in succ(c, t1):
            hv = h[v]
            if hv < INF and v not in avoid:
                heappush(heap, (t1 + hv, t1, v))
    return INF


def _at_within(path: list[Cell], cell: Cell, last_t: int) -> bool:
    """Whether ``path`` (resting at its end) is at ``cell`` at some time in ``[0, last_t]``."""
    if cell in path[: last_t + 1]:
        return True
    return len(path) <= last_t and path[-1] == cell


def corridor_branches(search, node, c: Conflict) -> list[tuple[int, str, int, int]] | None:  # type: ignore[no-untyped-def]
    """The two range-constraint branches for conflict ``c`` if it is a corridor conflict, else ``None``.

    A branch ``(agent, "r", cell, T)`` bars ``agent`` from ``cell`` at every time in ``[0, T]``.
    """
    kind, a, b, _t, u, v = c
    if kind not in (VERTEX, EDGE):
        return None
    dom: Domain = search.dom
    found = corridor(dom, u) or (corridor(dom, v) if kind == EDGE else None)
    if found is None:
        return None
    chain, e1, e2 = found
    cells = frozenset(chain)
    if search.starts[a] in cells or search.starts[b] in cells:
        return None
    ha, hb = dom.dist(search.goals[a]), dom.dist(search.goals[b])
    if ha[e2] < ha[e1] and hb[e1] < hb[e2]:
        a1, a2 = a, b
    elif ha[e1] < ha[e2] and hb[e2] < hb[e1]:
        a1, a2 = b, a
    else:
        return None  # not head-on
    k = len(chain)
    s1 = search._space(a1, node.cons[a1])
    s2 = search._space(a2, node.cons[a2])
    t1, t2 = earliest_arrival(s1, e2), earliest_arrival(s2, e1)
    if t1 >= INF or t2 >= INF:
        return None
    cache = search.__dict__.setdefault("_corridor_dist", {})  # static tables avoiding a corridor, per search
    h1 = cache.get((e2, cells))
    if h1 is None:
        h1 = cache[(e2, cells)] = _dist_avoiding(dom, e2, cells)
    h2 = cache.get((e1, cells))
    if h2 is None:
        h2 = cache[(e1, cells)] = _dist_avoiding(dom, e1, cells)
    r1 = min(earliest_arrival(s1, e2, cells, h1) - 1, t2 + k)
    r2 = min(earliest_arrival(s2, e1, cells, h2) - 1, t1 + k)
    if r1 < 0 or r2 < 0:
        return None
    if not (_at_within(node.paths[a1], e2, r1) and _at_within(node.paths[a2], e1, r2)):
        return None
    return [(a1, "r", e2, r1), (a2, "r", e1, r2)]
