"""Rectangle reasoning for CBS on 4-connected grids (Li, Harabor, Stuckey, Ma & Koenig, AAAI 2019,
"Symmetry-breaking constraints for grid-based multi-agent path finding"; with MDDs as in Li, Harabor, Stuckey,
Felner, Ma & Koenig, AIJ 2021, "Pairwise symmetry reasoning for multi-agent path finding search", CBSH-RM).

Two agents whose shortest paths cross a rectangle in the same diagonal direction, one from its west side to its
east side and the other from its south side to its north side (in a frame where both move "up and right"), meet
at some cell of the rectangle at the same time whichever of their many equal-cost paths they take: plain CBS
splits on one cell after another. Rectangle reasoning splits once, on *barrier constraints*: either the
west-entering agent is not on the rectangle's far column at the times it would reach those cells moving
Manhattan-optimally, or the south-entering agent is not on its far row at its times.

Notation, in the frame (``X``, ``Y`` the grid coordinates times the direction signs): the conflict is at cell
``v`` at time ``t``; ``phi(c) = X + Y``; a cell's *on-time* time is ``tau(c) = t - phi(v) + phi(c)`` (when an
agent moving only up and right without waiting, through ``v`` at ``t``, is there). ``S_i`` (at ``t_i``) is where
agent ``i``'s path starts to be Manhattan-optimal towards ``v``, ``G_i`` where it stops after ``v``; the
rectangle's corners are ``Rs = max(S_1, S_2)`` and ``Rg = min(G_1, G_2)`` (per coordinate). The west agent ``w``
starts on ``Rs``'s row (``S_w.Y = Rs.Y``), the south agent ``s`` on its column; barrier ``B_w`` = the column
``X = Rg.X``, ``Rs.Y <= Y <= Rg.Y``; ``B_s`` = the row ``Y = Rg.Y``, ``Rs.X <= X <= Rg.X``; each cell at its
on-time time.

Why no solution is lost. Suppose agent ``w`` is at ``b in B_w`` at ``tau(b)`` and ``s`` at ``b' in B_s`` at
``tau(b')``. At time ``t_w`` agent ``w`` was at some cell ``c`` it can reach by then (grid distance from its start
``<= t_w``) and from which ``b`` is reachable in ``tau(b) - t_w = phi(b) - phi(S_w)`` steps. A barrier cell is
kept only if every such ``c`` is *on time* (``phi(c) = phi(S_w)``) and west of the rectangle (``c.X <= Rs.X``,
``c.Y >= Rs.Y``); then ``phi(b) - phi(c) <= |c - b| <= phi(b) - phi(c)``, so ``w`` moved only up and right from
``c`` to ``b``, on time at every cell, crossing the rectangle from its west side to its east side; likewise ``s``
from its south side to its north side. Two such 4-connected paths share a cell ``q`` of the rectangle, and both
are there at ``tau(q)``: a vertex conflict. So every conflict-free solution meets one child's constraints
(the barriers are *mutually disjunctive*), whatever the agents' costs, and CBS stays optimal. The filter matters
where an agent waited or detoured before ``t_w``: it could then be ahead of its on-time front, reach a barrier
cell on time by another way, and cross the rectangle late; those barrier cells are dropped (a weaker constraint
keeps the argument). For an agent Manhattan-optimal from its start (``t_w = 0``) every cell is kept.

A rectangle is used only when both current paths break their barriers (each child differs from the node) and the
barriers are more than the conflict's own cell. Its class is how many agents' MDDs the barriers cut (every
equal-cost path breaks it, so that agent's cost must rise): 2 cardinal, 1 semi-cardinal, 0 non-cardinal; the
largest class wins, then the largest area.
"""

from __future__ import annotations

from typing import Any

from mrsched.planning.conflicts import VERTEX, Conflict
from mrsched.types import Cell

#: A barrier branch: (agent, "V", the vertex keys it may not occupy, 0) — :meth:`HighLevel._child`'s kind "V".
Branch = tuple[int, str, frozenset[int], int]
#: The pruned BFS of a start-time front gives up (the barrier is refused) beyond this many cells.
MAX_FRONT = 4000
#: Start and goal candidates per agent (the run's ends first, then MDD singletons inside the run).
MAX_CANDIDATES = 3
#: Other vertex conflicts of a node tried for a better rectangle than the chosen conflict's.
MAX_SCAN = 12
#: The per-search memos (rectangles by conflict, paths and constraint sets; start-time fronts) are cleared beyond
#: this many entries, so a long search's memory stays bounded.
MAX_MEMO = 20_000
#: The scan runs only when the chosen conflict's class is below this: 1, beside a non-cardinal conflict only.
#: (Scanning beside a semi-cardinal one too, 2, cost more than it saved: CBS with corridor, rectangle and target
#: claims took 14.9 s instead of 1.4 s on warehouse-10-20-10-2-1 scenario 2 with 100 agents, 48.6 s instead of
#: 27 s on random-32-32-20 scenario 1 with 50; scanning beside cardinal ones as well had not helped the latter.)
SCAN_BELOW = 1


def _levels(search: Any, node: Any, i: int) -> list[set[Cell]] | None:
    """Agent ``i``'s MDD levels at its current cost (the full MDD, through the search's own accessor)."""
    get = getattr(search, "_mdd_levels", None)
    return get(node, i) if get is not None else search._mdd(node, i)


def _candidates(path: list[Cell], t: int, v: Cell, w: int, levels: list[set[Cell]] | None
                ) -> list[tuple[int, int]]:
    """(start, goal) times of Manhattan-optimal stretches of ``path`` through ``(v, t)``.

    Starts: the earliest time from which the path runs Manhattan-optimally to ``v``, then MDD singletons after
    it; for each start, goals: the latest time up to which the path stays Manhattan-optimal from that start,
    then MDD singletons before it (singletons decide whether a barrier cuts the MDD).
    """

    def md(c: Cell, d: Cell) -> int:
        return abs(c % w - d % w) + abs(c // w - d // w)

    lo = t
    while lo > 0 and md(path[lo - 1], v) == t - lo + 1:
        lo -= 1
    starts = [lo]
    if levels is not None:
        starts += [s for s in range(lo + 1, t) if len(levels[s]) == 1][: MAX_CANDIDATES - 1]
    last = len(path) - 1
    out = []
    for s in starts:
        src = path[s]
        hi = t
        while hi < last and md(path[hi + 1], src) == hi + 1 - s:
            hi += 1
        out.append((s, hi))
        if levels is not None:
            out += [(s, g) for g in range(hi - 1, t, -1) if len(levels[g]) == 1][: MAX_CANDIDATES - 1]
    return out


def _front(dom: Any, start: Cell, t0: int, sx: int, sy: int, phi0: int, cache: dict) -> list[tuple[int, int]] | None:
    """Frame coordinates of the cells an agent starting at ``start`` can hold at time ``t0`` with ``phi >= phi0``.

    A breadth-first search to depth ``t0`` that drops a cell once ``phi(c) + (t0 - d(c)) < phi0`` (it cannot be
    on or ahead of the front by ``t0``; nothing behind it can either, so the kept distances stay exact).
    ``None`` if the front is larger than :data:`MAX_FRONT`.
    """
    key = (start, t0, sx, sy, phi0)
    if key in cache:
        return cache[key]
    w = dom.width
    nb = dom.neighbors

    def phi(c: Cell) -> int:
        return sx * (c % w) + sy * (c // w)

    out: list[tuple[int, int]] | None = []
    seen = {start}
    layer = [start]
    for d in range(t0 + 1):
        nxt = []
        for c in layer:
            if phi(c) >= phi0:
                out.append((sx * (c % w), sy * (c // w)))  # type: ignore[union-attr]
            if d == t0:
                continue
            for u in nb[c]:
                if u not in seen and phi(u) + t0 - d - 1 >= phi0:
                    seen.add(u)
                    nxt.append(u)
        if len(seen) > MAX_FRONT:
            out = None
            break
        layer = nxt
    cache[key] = out
    return out


def _sound_barrier(front: list[tuple[int, int]], phi0: int, t0: int, west: bool, rs: tuple[int, int],
                   barrier: list[tuple[int, int, int]]) -> list[tuple[int, int, int]]:
    """The barrier cells ``(X, Y, tau)`` no front cell other than an on-time one on the agent's side can reach in
    time (see the module docstring); the others are dropped."""
    bad: set[int] = set()
    for X, Y in front:
        if X + Y == phi0 and ((X <= rs[0] and Y >= rs[1]) if west else (Y <= rs[1] and X >= rs[0])):
            continue
        for j, (bx, by, tb) in enumerate(barrier):
            if j not in bad and abs(bx - X) + abs(by - Y) <= tb - t0:
                bad.add(j)
    return [b for j, b in enumerate(barrier) if j not in bad] if bad else barrier


def _at(path: list[Cell], t: int) -> Cell:
    return path[t] if t < len(path) else path[-1]


def _cuts(levels: list[set[Cell]] | None, moves: Any, barrier: dict[int, Cell]) -> bool:
    """Whether every path of the MDD is at some barrier cell at its time (so the agent's cost must rise)."""
    if levels is None:
        return False
    last = len(levels) - 1
    goal = next(iter(levels[last]))
    if any(tb >= last and cell == goal for tb, cell in barrier.items()):
        return True  # the agent rests on its goal at that time on every path
    reach = {c for c in levels[0] if barrier.get(0) != c}
    for t in range(1, last + 1):
        bt = barrier.get(t)
        reach = {c for c in levels[t] if c != bt and any(u in reach for u in moves[c])}
        if not reach:
            return True
    return False


def rectangle_branches(search: Any, node: Any, c: Conflict) -> list[Branch] | None:
    """Barrier branches for the node's best rectangle, if it beats splitting the chosen conflict ``c``.

    A rectangle scores its class (2, 1, 0, see the module docstring) plus one half, an ordinary conflict its class:
    so a rectangle wins ties, and a cardinal rectangle wins over a cardinal conflict. ``c``'s own rectangle is
    tried first; if ``c`` is non-cardinal (:data:`SCAN_BELOW`), the node's other vertex conflicts are tried too
    (up to :data:`MAX_SCAN`, most cardinal first), because a rectangle is seldom cardinal as a vertex conflict and
    so is seldom the one chosen. ``None``: split ``c`` as usual.
    """
    classes = node.classes
    score = classes[node.conflicts.index(c)] if classes else 0
    best = None
    own = find_rectangle(search, node, c)
    if own is not None and own[0][0] + 0.5 > score:
        score, best = own[0][0] + 0.5, own[1]
    if score >= SCAN_BELOW or not classes:
        return best  # beside a cardinal or semi-cardinal conflict only its own rectangle is tried (SCAN_BELOW)
    order = sorted((i for i, d in enumerate(node.conflicts) if d[0] == VERTEX and d is not c),
                   key=lambda i: -classes[i])[:MAX_SCAN]
    for i in order:
        found = find_rectangle(search, node, node.conflicts[i])
        if found is not None and found[0][0] + 0.5 > score:
            score, best = found[0][0] + 0.5, found[1]
            if score >= 2.5:
                break
    return best


def _turns(path: list[Cell], t: int) -> tuple[int, int] | None:
    """The moves into and out of ``path[t]`` (``None`` if the agent waits or turns back there)."""
    if t < 1 or t + 1 >= len(path):
        return None
    into, out = path[t] - path[t - 1], path[t + 1] - path[t]
    if into == 0 or out == 0 or into == -out:
        return None
    return into, out


def find_rectangle(search: Any, node: Any, c: Conflict) -> tuple[tuple[int, int], list[Branch]] | None:
    """The best rectangle through vertex conflict ``c``: ((class, area), its two barrier branches), or ``None``.

    The answer depends only on the conflict, the two paths and the two constraint sets (which fix the MDDs), and
    children share those with their parents, so it is cached per search by them (by identity, the objects kept).
    """
    kind, a, b, t, v, _ = c
    if kind != VERTEX or t == 0:
        return None
    paths = (node.paths[a], node.paths[b])
    memo = search.memos.setdefault("rectangle", {})
    key = (c, id(paths[0]), id(paths[1]), id(node.cons[a]), id(node.cons[b]))
    hit = memo.get(key)
    if hit is not None and hit[0][0] is paths[0] and hit[0][1] is paths[1] and hit[0][2] is node.cons[a] \
            and hit[0][3] is node.cons[b]:
        return hit[1]
    found = _find(search, node, c, paths)
    if len(memo) > MAX_MEMO:
        memo.clear()
    memo[key] = ((paths[0], paths[1], node.cons[a], node.cons[b]), found)
    return found


def _find(search: Any, node: Any, c: Conflict, paths: tuple[list[Cell], list[Cell]]
          ) -> tuple[tuple[int, int], list[Branch]] | None:
    _kind, a, b, t, v, _ = c
    ta, tb = _turns(paths[0], t), _turns(paths[1], t)
    if ta is None or tb is None:
        return None
    moves = {*ta, *tb}
    if len(moves) > 2 or any(-m in moves for m in moves):
        return None  # more than two directions, or two opposite ones: not one diagonal direction
    dom = search.dom
    w = dom.width
    h = dom.n // w
    agents = (a, b)
    levels = (_levels(search, node, a), _levels(search, node, b))
    cands = [_candidates(paths[k], t, v, w, levels[k]) for k in (0, 1)]
    cache = search.memos.setdefault("rectangle_fronts", {})
    if len(cache) > MAX_MEMO:
        cache.clear()
    shapes: dict[tuple, tuple[int, list[dict[int, Cell]]]] = {}
    for s1, g1 in cands[0]:
        for s2, g2 in cands[1]:
            found = _rectangle(search, dom, w, h, agents, paths, (s1, s2), (g1, g2), t, v, cache)
            if found is not None:
                area, cells = found
                shapes.setdefault(tuple(tuple(sorted(x.items())) for x in cells), (area, cells))
    best: tuple[tuple[int, int], list[dict[int, Cell]]] | None = None
    for area, cells in sorted(shapes.values(), key=lambda x: -x[0]):
        klass = _cuts(levels[0], dom.moves, cells[0]) + _cuts(levels[1], dom.moves, cells[1])
        if best is None or (klass, area) > best[0]:
            best = ((klass, area), cells)
            if klass == 2:
                break
    if best is None:
        return None
    vk = dom.vertex_key
    return best[0], [(agents[k], "V", frozenset(vk(tb, cell) for tb, cell in best[1][k].items()), 0) for k in (0, 1)]


def _rectangle(search: Any, dom: Any, w: int, h: int, agents: tuple[int, int], paths: tuple[list[Cell], list[Cell]],
               ts: tuple[int, int], tg: tuple[int, int], t: int, v: Cell, cache: dict
               ) -> tuple[int, list[dict[int, Cell]]] | None:
    """The rectangle of one choice of start and goal times: (area, each agent's barrier {time: cell}), or ``None``."""
    S = [paths[k][ts[k]] for k in (0, 1)]
    G = [paths[k][tg[k]] for k in (0, 1)]
    if S[0] == S[1]:
        return None
    sxy = [(s % w, s // w) for s in S]
    gxy = [(g % w, g // w) for g in G]
    dx = [gxy[k][0] - sxy[k][0] for k in (0, 1)]
    dy = [gxy[k][1] - sxy[k][1] for k in (0, 1)]
    if dx[0] * dx[1] < 0 or dy[0] * dy[1] < 0:
        return None  # not the same diagonal direction
    sx = -1 if dx[0] + dx[1] < 0 else 1
    sy = -1 if dy[0] + dy[1] < 0 else 1
    SX = [sx * p[0] for p in sxy]
    SY = [sy * p[1] for p in sxy]
    GX = [sx * p[0] for p in gxy]
    GY = [sy * p[1] for p in gxy]
    rs = (max(SX), max(SY))
    rg = (min(GX), min(GY))
    if rs == rg:
        return None  # the rectangle is the conflict's cell: the usual split
    roles = [(k, 1 - k) for k in (0, 1) if SY[k] == rs[1] and SX[1 - k] == rs[0]]
    if not roles:
        return None  # one start lies inside the other's approach: not a rectangle conflict
    wk, sk = roles[0]
    off = t - (sx * (v % w) + sy * (v // w))  # tau(c) = off + phi(c)
    col = [(rg[0], Y, off + rg[0] + Y) for Y in range(rs[1], rg[1] + 1)]
    row = [(X, rg[1], off + X + rg[1]) for X in range(rs[0], rg[0] + 1)]
    out: list[dict[int, Cell]] = [{}, {}]
    for k, line, west in ((wk, col, True), (sk, row, False)):
        free = [(X, Y, tb) for X, Y, tb in line
                if 0 <= sx * X < w and 0 <= sy * Y < h and dom.is_free(sy * Y * w + sx * X)]
        if not any(_at(paths[k], tb) == sy * Y * w + sx * X for X, Y, tb in free):
            return None  # the current path keeps this barrier: the child would not differ
        phi0 = SX[k] + SY[k]
        front = _front(dom, search.starts[agents[k]], ts[k], sx, sy, phi0, cache)
        if front is None:
            return None
        kept = _sound_barrier(front, phi0, ts[k], west, rs, free)
        cells = {tb: sy * Y * w + sx * X for X, Y, tb in kept}
        if not any(_at(paths[k], tb) == cell for tb, cell in cells.items()):
            return None
        out[k] = cells
    if len(out[0]) + len(out[1]) <= 2:
        return None
    return (rg[0] - rs[0] + 1) * (rg[1] - rs[1] + 1), out
