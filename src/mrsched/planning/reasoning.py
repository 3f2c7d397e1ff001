"""Corridor reasoning for CBS (Li, Gange, Harabor, Stuckey, Ma & Koenig, ICAPS 2020, "New techniques for pairwise
symmetry breaking in multi-agent path finding").

Two agents that meet head-on inside a corridor (a chain of ``k`` cells of degree 2 between endpoints ``e1`` and
``e2``) cannot pass each other: one of them goes through first. Plain CBS learns that one time step at a time;
corridor reasoning splits once, on range constraints. With ``a1`` heading for ``e2`` and ``a2`` for ``e1``,
``t_i(e)`` the earliest time agent ``i`` can be at ``e`` under its constraints and ``t'_i(e)`` the same without
using the corridor: either ``a1`` is not at ``e2`` at any time in ``[0, min(t'_1(e2) - 1, t_2(e1) + k)]`` or
``a2`` is not at ``e1`` at any time in ``[0, min(t'_2(e1) - 1, t_1(e2) + k)]``.

Why no solution is lost: if ``a1`` were at ``e2`` at some time in its range, its first arrival there came
through the corridor (a first arrival from outside comes no earlier than ``t'_1(e2)``, the earliest arrival at
``e2`` from a cell outside the chain, found by a search that may still dip into the chain), and the same for
``a2`` at ``e1``. Two agents in a chain cannot pass each other, so one of them is out of the way (left through
the end the other one needs) before the other completes its crossing, and that one arrives at least ``k + 1``
steps after the first one's earliest arrival — outside its range. This holds when both agents start outside the
corridor and also when one of them starts inside it (it must leave through ``e1`` before ``a2`` can reach
``e1``, and then comes to ``e2`` from outside or after ``a2``); two agents inside are split as usual.

*Corridor-target* (as in CBSH2-RTC): agent ``g``'s goal lies inside a corridor that agent ``p`` (starting outside)
crosses towards endpoint ``e``. Either ``p`` is not at ``e`` at any time in ``[0, t'_p(e) - 1]`` (then it does not
come through the corridor), or it passes ``g``'s goal at some time ``>= t_p(goal)``, and ``g`` must arrive there
for good only afterwards: ``g``'s last arrival is at ``t_p(goal) + 1`` or later (a length constraint).

Either split is used only when both current paths break their constraint, so each child differs from the node;
otherwise the conflict is split as usual.
"""

from __future__ import annotations

from heapq import heappop, heappush

from mrsched.planning.conflicts import EDGE, TARGET, VERTEX, Conflict
from mrsched.planning.space import INF, AgentSpace, Domain
from mrsched.types import Cell

#: The static distance tables of outside arrivals a search keeps (each as long as the map; cleared when full).
MAX_TABLES = 256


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
    """Static distances to ``target`` that do not pass through ``avoid`` (BFS; compiled on the native engine)."""
    nat = dom.backend.native
    if nat is not None:  # an array('q'): the native searches read it in place
        return nat.dist_avoiding(dom, target, list(avoid))  # type: ignore[return-value]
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
    nat = space.dom.backend.native
    if nat is not None:  # the same search compiled (tests/planning/test_engines.py); h=None: the domain's table
        if h is None and avoid:
            h = _dist_avoiding(space.dom, target, avoid)
        return nat.first_arrival(space, target, h, list(avoid), [])
    if h is None:
        h = space.dom.dist(target) if not avoid else _dist_avoiding(space.dom, target, avoid)
    return _first_arrival(space, target, h, avoid, frozenset())


def earliest_outside_arrival(space: AgentSpace, target: Cell, chain: list[Cell], h: list[int]) -> int:
    """The earliest time the agent can be at endpoint ``target`` of corridor ``chain`` for the first time coming
    from a cell outside the chain (or INF); the chain may be entered on the way (and left again by its other end).

    Space-time A* with ``h`` (:func:`_outside_table`) as its consistent heuristic; ``target`` is a terminal state,
    never generated from a chain cell. A lower bound on (so never later than) any such arrival, which keeps the
    corridor split sound whatever the agent's constraints make a detour into the chain worth.
    """
    start = space.start
    if start == target:
        return 0
    nat = space.dom.backend.native
    if nat is not None:
        return nat.first_arrival(space, target, h, [], list(chain))
    return _first_arrival(space, target, h, frozenset(), frozenset(chain))


def _first_arrival(space: AgentSpace, target: Cell, h: list[int], avoid: frozenset[Cell],
                   no_entry_from: frozenset[Cell]) -> int:
    """The pure-Python reference of the native ``first_arrival``: space-time A* to ``target`` with heuristic ``h``,
    never entering ``avoid`` and never stepping onto ``target`` from a cell of ``no_entry_from``; INF if none."""
    start = space.start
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
        guarded = c in no_entry_from
        for v in succ(c, t1):
            if (guarded and v == target) or v in avoid:
                continue
            hv = h[v]
            if hv < INF:
                heappush(heap, (t1 + hv, t1, v))
    return INF


def _outside_table(dom: Domain, chain: list[Cell], e1: Cell, e2: Cell, target: Cell) -> list[int]:
    """Static distances to endpoint ``target`` whose last step comes from outside the chain: outside the chain
    the distances avoiding it, inside it the way out through the other end and around."""
    table = _dist_avoiding(dom, target, frozenset(chain))
    k = len(chain)
    other = e1 if target == e2 else e2
    if table[other] < INF:
        for j, c in enumerate(chain):  # chain[0] is next to e1, chain[-1] next to e2
            table[c] = (j + 1 if other == e1 else k - j) + table[other]
    return table


def _at_within(path: list[Cell], cell: Cell, last_t: int) -> bool:
    """Whether ``path`` (resting at its end) is at ``cell`` at some time in ``[0, last_t]``."""
    if cell in path[: last_t + 1]:
        return True
    return len(path) <= last_t and path[-1] == cell


def corridor_branches(search, node, c: Conflict) -> list[tuple[int, str, int, int]] | None:  # type: ignore[no-untyped-def]
    """The two branches for conflict ``c`` if it is a corridor conflict (head-on, or corridor-target), else ``None``.

    A branch ``(agent, "r", cell, T)`` bars ``agent`` from ``cell`` at every time in ``[0, T]``; ``(agent, "l", T, 0)``
    makes its last arrival at its goal ``T`` or later.
    """
    kind, a, b, _t, u, v = c
    if kind not in (VERTEX, EDGE, TARGET):
        return None
    dom: Domain = search.dom
    found = corridor(dom, u) or (corridor(dom, v) if kind == EDGE else None)
    if found is None:
        return None
    head_on = _head_on(search, node, a, b, found) if kind != TARGET else None
    return head_on or _corridor_target(search, node, a, b, found)


def _outside(search, chain: list[Cell], e1: Cell, e2: Cell, target: Cell) -> list[int]:  # type: ignore[no-untyped-def]
    cache = search.memos.setdefault("corridor_dist", {})  # static tables of outside arrivals, per search
    key = (target, chain[0], chain[-1])
    table = cache.get(key)
    if table is None:
        if len(cache) >= MAX_TABLES:
            cache.clear()  # one table per (endpoint, stretch) is a map's worth of ints: keep at most MAX_TABLES
        table = cache[key] = _outside_table(search.dom, chain, e1, e2, target)
    return table


def _heading(search, node, i: int, found: tuple[list[Cell], Cell, Cell]  # type: ignore[no-untyped-def]
             ) -> tuple[Cell, Cell] | None:
    """(the end agent ``i`` enters the corridor by, where it is heading): the other end, or its goal inside."""
    chain, e1, e2 = found
    goal = search.goals[i]
    if goal in chain:
        path = node.paths[i]
        at = path.index(goal)
        came = next((x for x in reversed(path[:at]) if x == e1 or x == e2), None)
        return None if came is None else (came, goal)
    h = search.dom.dist(goal)
    if h[e2] < h[e1]:
        return e1, e2
    if h[e1] < h[e2]:
        return e2, e1
    return None


def _head_on(search, node, a: int, b: int, found: tuple[list[Cell], Cell, Cell]  # type: ignore[no-untyped-def]
             ) -> list[tuple[int, str, int, int]] | None:
    chain, e1, e2 = found
    ha, hb = _heading(search, node, a, found), _heading(search, node, b, found)
    if ha is None or hb is None or ha[0] == hb[0]:
        return None  # not head-on
    (a1, (_, x1)), (a2, (_, x2)) = ((a, ha), (b, hb)) if ha[0] == e1 else ((b, hb), (a, ha))
    k = len(chain)
    pos = {c: j for j, c in enumerate(chain)}
    pos[e1], pos[e2] = -1, k
    p1, p2 = pos[x1], pos[x2]  # a1 moves up the chain towards x1, a2 down towards x2
    if p2 >= p1 - 1:
        return None  # nothing to cross between their targets
    sub = chain[p2 + 1:p1]  # the stretch both must cross, from x2's side to x1's
    inside = frozenset(sub)
    s1c, s2c = search.starts[a1], search.starts[a2]
    if s1c in (x1, x2) or s2c in (x1, x2) or (s1c in inside and s2c in inside):
        return None
    ks = len(sub)
    s1 = search._space(a1, node.cons[a1])
    s2 = search._space(a2, node.cons[a2])
    t1, t2 = earliest_arrival(s1, x1), earliest_arrival(s2, x2)
    if t1 >= INF or t2 >= INF:
        return None
    r1 = min(earliest_outside_arrival(s1, x1, sub, _outside(search, sub, x2, x1, x1)) - 1, t2 + ks)
    r2 = min(earliest_outside_arrival(s2, x2, sub, _outside(search, sub, x2, x1, x2)) - 1, t1 + ks)
    if r1 < 0 or r2 < 0:
        return None
    if not (_at_within(node.paths[a1], x1, r1) and _at_within(node.paths[a2], x2, r2)):
        return None
    return [(a1, "r", x1, r1), (a2, "r", x2, r2)]


def _corridor_target(search, node, a: int, b: int, found: tuple[list[Cell], Cell, Cell]  # type: ignore[no-untyped-def]
                     ) -> list[tuple[int, str, int, int]] | None:
    chain, e1, e2 = found
    cells = frozenset(chain)
    for g, p in ((a, b), (b, a)):
        goal = search.goals[g]
        if goal not in cells or search.starts[p] in cells:
            continue
        path = node.paths[p]
        try:
            at = path.index(goal)
        except ValueError:
            continue
        out = next((x for x in path[at + 1:] if x == e1 or x == e2), None)
        if out is None:
            continue  # the passing agent does not come out of the corridor on its current path
        sp = search._space(p, node.cons[p])
        tg = earliest_arrival(sp, goal)
        if tg >= INF:
            continue
        last = tg + 1
        r = earliest_outside_arrival(sp, out, chain, _outside(search, chain, e1, e2, out)) - 1
        # no way round (INF): any cap keeps the split sound (a weaker constraint); this one outlasts both paths
        r = min(r, len(path) + len(node.paths[g]) + len(chain))
        if r < 0 or len(node.paths[g]) - 1 >= last or not _at_within(path, out, r):
            continue
        return [(g, "l", last, 0), (p, "r", out, r)]
    return None
