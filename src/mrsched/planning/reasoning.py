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


def earliest_arrival(space: AgentSpace, target: Cell, avoid: frozenset[Cell] = frozenset()) -> int:
    """The earliest time the agent can be at ``target`` under its constraints, not entering ``avoid`` (or INF)."""
    if space.start == target:
        return 0
    front = {space.start}
    ts = space.t_static
    t = 0
    while front:
        t += 1
        nxt = set()
        for c in front:
            for v in space.successors(c, t):
                if v not in avoid:
                    nxt.add(v)
        if target in nxt:
            return t
        if t > ts and nxt == front:
            return INF  # past the last constraint nothing changes any more
        front = nxt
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
    r1 = min(earliest_arrival(s1, e2, cells) - 1, t2 + k)
    r2 = min(earliest_arrival(s2, e1, cells) - 1, t1 + k)
    if r1 < 0 or r2 < 0:
        return None
    if not (_at_within(node.paths[a1], e2, r1) and _at_within(node.paths[a2], e1, r2)):
        return None
    return [(a1, "r", e2, r1), (a2, "r", e1, r2)]
