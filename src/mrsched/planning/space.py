"""Explicit search spaces: a grid domain (static obstacles, distance tables) and one agent's constraints.

Every low-level search gets an :class:`AgentSpace` built for one agent and one set of constraints; nothing is
mutated between calls (unlike libMultiRobotPlanning's ``setLowLevelContext``), so searches are re-entrant.
The grid questions live here, not in the searches: which moves a constrained agent may make
(:meth:`AgentSpace.successors`, the one neighbour-and-constraint test), the cell-time keys
(:meth:`Domain.vertex_key`, :meth:`Domain.edge_key`), corridors (:meth:`Domain.corridor_order_problem`) and
MDD layers (:meth:`AgentSpace.mdd`).

Encodings (ints only, for speed): a space-time vertex is ``t * n + cell``; a move ``u -> v`` arriving at
time ``t`` is ``(t * n + u) * n + v``, with ``n`` the number of grid cells.
"""

from __future__ import annotations

from array import array
from collections import deque
from collections.abc import Iterable

from mrsched.planning import engine
from mrsched.types import Cell
from mrsched.world.grid import Grid

INF = 1 << 60


class Domain:
    """A grid with extra permanently blocked cells, free 4-neighbours and cached BFS distances (lists)."""

    __slots__ = ("grid", "n", "width", "obstacles", "neighbors", "_moves", "_base", "backend", "_dist", "_twin",
                 "_free", "plan_memo", "infeasible_memo")

    def __init__(self, grid: Grid, obstacles: Iterable[Cell] = (), base: Domain | None = None,
                 backend: str | engine.Backend | None = None) -> None:
        """``base``: a domain of the same grid without obstacles, whose tables are copied and patched only next to
        the obstacles (the lifelong planners make one domain per set of stationary robots, call after call).
        ``backend``: the engine that runs this domain's searches (``"python"``, ``"native"``, a
        :class:`~mrsched.planning.engine.Backend`); ``None``: ``base``'s, else the process default."""
        self.grid = grid
        if backend is None and base is not None:
            backend = base.backend
        #: the engine of every search over this domain (:mod:`mrsched.planning.engine`)
        self.backend: engine.Backend = engine.get(backend)
        self.n = grid.size
        self.width = grid.width
        self.obstacles = frozenset(obstacles)
        obs = self.obstacles
        self._moves: list[tuple[Cell, ...]] | None = None  # made on first use (the native engine has its own)
        self._base = None
        if obs and base is not None and base.grid is grid and not base.obstacles:
            gnb = grid.neighbors
            self.neighbors = list(gnb)
            self._base = base
            for c in {v for o in obs for v in gnb[o]}:  # only a cell next to an obstacle loses a neighbour
                self.neighbors[c] = tuple(v for v in gnb[c] if v not in obs)
        elif obs:
            self.neighbors = [tuple(v for v in nb if v not in obs) for nb in grid.neighbors]
        else:
            self.neighbors = grid.neighbors
        self._dist: dict[Cell, list[int]] = {}
        self._twin = None  # the native backend's twin of this domain (NativeBackend.twin), built on first use
        self._free: bytearray | None = None  # free_mask(), made on first use
        #: plans memoised by the high level (HighLevel._low_first), bounded there
        self.plan_memo: dict = {}
        self.infeasible_memo: set = set()

    @property
    def moves(self) -> list[tuple[Cell, ...]]:
        """``moves[c]``: the cells an agent at ``c`` may be at one step later (its free neighbours, then ``c``)."""
        mv = self._moves
        if mv is None:
            base = self._base
            if base is not None:  # the base's moves, patched next to the obstacles
                mv = list(base.moves)
                gnb, nbs = self.grid.neighbors, self.neighbors
                for c in {v for o in self.obstacles for v in gnb[o]}:
                    mv[c] = (*nbs[c], c)
            else:
                mv = [(*nb, c) for c, nb in enumerate(self.neighbors)]
            self._moves = mv
        return mv

    def vertex_key(self, t: int, c: Cell) -> int:
        """The space-time vertex ``(c, t)`` as one int."""
        return t * self.n + c

    def edge_key(self, t: int, u: Cell, v: Cell) -> int:
        """The move ``u -> v`` arriving at time ``t`` as one int."""
        return (t * self.n + u) * self.n + v

    def is_free(self, c: Cell) -> bool:
        return 0 <= c < self.n and bool(self.grid.free[c]) and c not in self.obstacles

    def dist(self, goal: Cell) -> list[int]:
        """Shortest 4-connected distance to ``goal`` avoiding obstacles (``INF`` where unreachable)."""
        table = self._dist.get(goal)
        if table is None and self.backend.native is not None:
            table = self._dist[goal] = self.backend.native.dist(self, goal)  # the same BFS, compiled
        if table is None:
            table = [INF] * self.n
            if self.is_free(goal):
                table[goal] = 0
                dq = deque([goal])
                nb = self.neighbors
                pop, push = dq.popleft, dq.append
                while dq:
                    c = pop()
                    d = table[c] + 1
                    for v in nb[c]:
                        if table[v] == INF:
                            table[v] = d
                            push(v)
            self._dist[goal] = table
        return table

    def distance(self, cell: Cell, goal: Cell) -> int:
        """``dist(goal)[cell]``; on the native engine looked up in its table, without copying the table out."""
        nat = self.backend.native
        if nat is not None and goal not in self._dist:
            return nat.module.dist_at(nat.twin(self), goal, cell)
        return self.dist(goal)[cell]

    def free_mask(self) -> bytearray:
        """``free_mask()[c]`` is 1 where :meth:`is_free` holds (made once per domain)."""
        mask = self._free
        if mask is None:
            mask = self._free = bytearray(self.grid.free.tobytes())  # a bool array: one 0/1 byte a cell
            for c in self.obstacles:
                mask[c] = 0
        return mask

    def precheck(self, starts: list[Cell], goals: list[Cell]) -> str | None:
        """Reasons an instance is infeasible that are cheap to see (shared cell, blocked or unreachable goal)."""
        if len(starts) != len(goals):
            return f"{len(starts)} starts but {len(goals)} goals"
        xy = self.grid.xy
        for what, cells in (("start", starts), ("goal", goals)):
            seen: dict[Cell, int] = {}
            for i, c in enumerate(cells):
                if not self.is_free(c):
                    return f"agent {i}: {what} {xy(c) if 0 <= c < self.n else c} is not a free cell"
                if c in seen:
                    return f"agents {seen[c]} and {i} share the {what} {xy(c)}"
                seen[c] = i
        for i, (s, g) in enumerate(zip(starts, goals, strict=True)):
            if self.distance(s, g) >= INF:
                return f"agent {i}: goal {xy(g)} is unreachable from {xy(s)}"
        return self.corridor_order_problem(starts, goals)

    def corridor_order_problem(self, starts: list[Cell], goals: list[Cell]) -> str | None:
        """Agents in a component that is a simple path (a corridor) cannot pass each other: order must match."""
        nb = self.neighbors
        comp_of: dict[Cell, int] = {}
        for s in starts:
            if s in comp_of:
                continue
            # collect the component; give up as soon as it is not a simple path
            cells = [s]
            comp_of[s] = s
            stack = [s]
            is_path = True
            while stack and is_path:
                c = stack.pop()
                if len(nb[c]) > 2:
                    is_path = False  # a junction: not a corridor, stop here (the cells seen so far stay marked)
                    break
                for v in nb[c]:
                    k = comp_of.get(v)
                    if k is None:
                        comp_of[v] = s
                        cells.append(v)
                        stack.append(v)
                    elif k != s:  # marked by a search that stopped at a junction of this same component
                        is_path = False
                        break
            if not is_path:
                continue
            ends = [c for c in cells if len(nb[c]) <= 1]
            if not ends:
                continue  # a cycle: agents can rotate, nothing to conclude cheaply
            order: dict[Cell, int] = {}
            prev, cur = -1, ends[0]
            while cur >= 0:
                order[cur] = len(order)
                nxt = [v for v in nb[cur] if v != prev]
                prev, cur = cur, (nxt[0] if nxt else -1)
            members = [i for i, c in enumerate(starts) if comp_of.get(c) == s]
            by_start = sorted(members, key=lambda i: order[starts[i]])
            by_goal = sorted(members, key=lambda i: order[goals[i]])
            if by_start != by_goal:
                return f"agents {by_start} are in a corridor and cannot pass each other to reach their goals"
        return None


class Constraints:
    """One agent's negative constraints, persistent (a child shares its parent's and adds one).

    ``vertex``: space-time vertices the agent may not occupy; ``edge``: moves it may not make;
    ``block_from[cell] = t``: the agent may not be at ``cell`` at any time ``>= t`` (target reasoning);
    ``min_arrival``: the agent's last arrival at its goal must be at time ``>= min_arrival`` (a length
    constraint: it may pass its goal earlier, but not rest there for good before then).
    """

    __slots__ = ("vertex", "edge", "block_from", "min_arrival", "_lists", "_times")

    def __init__(
        self,
        vertex: frozenset[int] = frozenset(),
        edge: frozenset[int] = frozenset(),
        block_from: dict[Cell, int] | None = None,
        min_arrival: int = 0,
    ) -> None:
        self.vertex = vertex
        self.edge = edge
        self.block_from = block_from or {}
        self.min_arrival = min_arrival
        self._lists: tuple[list[int], list[int], list[tuple[Cell, int]]] | None = None
        self._times: tuple[int, Cell, int, int] | None = None  # (n, goal, goal_min_t, t_static) last asked

    def lists(self) -> tuple[list[int], list[int], list[tuple[Cell, int]]]:
        """The sets as lists (vertex keys, move keys, (cell, time) pairs), as the native engine takes them; made
        once per set (a set is never changed after it is made, and a node's sets are planned against many times)."""
        out = self._lists
        if out is None:
            out = self._lists = (list(self.vertex), list(self.edge), list(self.block_from.items()))
        return out

    def assume_times(self, n: int, goal: Cell, goal_min_t: int, t_static: int) -> Constraints:
        """Record the derived times an :class:`AgentSpace` of ``goal`` on an ``n``-cell grid would compute from
        these sets, when the caller has kept them up to date (prioritized planning's growing reservations)."""
        self._times = (n, goal, goal_min_t, t_static)
        return self

    def with_vertex(self, key: int) -> Constraints:
        out = Constraints(self.vertex | {key}, self.edge, self.block_from, self.min_arrival)
        k = self._times
        if k is not None:  # the child's times follow from the parent's and the one new constraint
            n, goal, gmin, ts = k
            t, c = divmod(key, n)
            out._times = (n, goal, t + 1 if c == goal and t + 1 > gmin else gmin, t + 1 if t + 1 > ts else ts)
        return out

    def with_edge(self, key: int) -> Constraints:
        out = Constraints(self.vertex, self.edge | {key}, self.block_from, self.min_arrival)
        k = self._times
        if k is not None:
            n, goal, gmin, ts = k
            t = key // n // n
            out._times = (n, goal, gmin, t + 1 if t + 1 > ts else ts)
        return out

    def with_block(self, cell: Cell, t: int) -> Constraints:
        bf = dict(self.block_from)
        bf[cell] = min(t, bf.get(cell, INF))
        out = Constraints(self.vertex, self.edge, bf, self.min_arrival)
        k = self._times
        if k is not None and cell not in self.block_from:  # (a lowered block time: recomputed when asked)
            n, goal, gmin, ts = k
            out._times = (n, goal, INF if cell == goal else gmin, t + 1 if t + 1 > ts else ts)
        return out

    def with_min_arrival(self, t: int) -> Constraints:
        out = Constraints(self.vertex, self.edge, self.block_from, max(t, self.min_arrival))
        k = self._times
        if k is not None:
            n, goal, gmin, ts = k
            out._times = (n, goal, max(gmin, t), max(ts, t))
        return out


EMPTY = Constraints()


class AgentSpace:
    """The space-time search space of one agent: start, goal, heuristic table and constraints.

    ``goal_min_t`` is the earliest time the agent may arrive at its goal for good (one past the last vertex
    constraint on the goal, or the length constraint); ``t_static`` is a time after which no constraint
    applies, so states ``(cell, t >= t_static)`` are equivalent and the space is finite (an exhausted search
    means infeasible).
    """

    __slots__ = ("dom", "start", "goal", "cons", "goal_min_t", "t_static")

    def __init__(self, dom: Domain, start: Cell, goal: Cell, cons: Constraints = EMPTY) -> None:
        self.dom = dom
        self.start = start
        self.goal = goal
        self.cons = cons
        n = dom.n
        known = cons._times
        if known is not None and known[0] == n and known[1] == goal:
            self.goal_min_t, self.t_static = known[2], known[3]
            return
        gmin = cons.min_arrival
        tmax = max(0, cons.min_arrival - 1)
        for key in cons.vertex:
            t, c = divmod(key, n)
            if t > tmax:
                tmax = t
            if c == goal and t + 1 > gmin:
                gmin = t + 1
        for key in cons.edge:
            t = key // n // n
            if t > tmax:
                tmax = t
        for c, t in cons.block_from.items():
            if t > tmax:
                tmax = t
            if c == goal:
                gmin = INF  # the agent may never rest at its goal: infeasible
        self.goal_min_t = gmin
        self.t_static = tmax + 1
        cons._times = (n, goal, gmin, tmax + 1)  # the same set is searched for the same agent again and again

    @property
    def h(self) -> list[int]:
        """The heuristic: distances to the goal (the domain's cached BFS table)."""
        return self.dom.dist(self.goal)

    def successors(self, c: Cell, t1: int) -> list[Cell] | tuple[Cell, ...]:
        """The cells the agent may be at at time ``t1`` coming from ``c`` (neighbours first, then waiting).

        The one neighbour-and-constraint test: vertex constraints, range (``block_from``) constraints and edge
        constraints. The order is fixed (the domain's neighbour order, then ``c``): searches break ties by it.
        """
        mv = self.dom.moves[c]
        cons = self.cons
        vc, ec, bf = cons.vertex, cons.edge, cons.block_from
        if not (vc or ec or bf):
            return mv
        n = self.dom.n
        base = t1 * n
        ebase = (base + c) * n
        out = []
        for v in mv:
            if vc and base + v in vc:
                continue
            if bf and bf.get(v, INF) <= t1:
                continue
            if ec and ebase + v in ec:
                continue
            out.append(v)
        return out

    def valid_path(self, path: list[Cell]) -> bool:
        """Whether ``path`` satisfies this space's constraints and moves (used by tests and assertions)."""
        if not path or path[0] != self.start or path[-1] != self.goal:
            return False
        if len(path) - 1 < self.goal_min_t:
            return False
        if any(path[t] not in self.successors(path[t - 1], t) for t in range(1, len(path))):
            return False
        return self.cons.block_from.get(self.goal, INF) == INF

    def mdd(self, cost: int) -> list[set[Cell]] | None:
        """Multi-valued decision diagram: per time step, the cells on some path of exactly ``cost`` steps."""
        nat = self.dom.backend.native
        if nat is not None:
            return nat.mdd(self, cost)
        hd = self.h
        levels: list[set[Cell]] = [{self.start}]
        for t in range(1, cost + 1):
            nxt: set[Cell] = set()
            rem = cost - t
            for c in levels[-1]:
                for v in self.successors(c, t):
                    if v not in nxt and hd[v] <= rem:
                        nxt.add(v)
            levels.append(nxt)
        if self.goal not in levels[cost]:
            return None
        levels[cost] = {self.goal}
        for t in range(cost - 1, -1, -1):
            after = levels[t + 1]
            levels[t] = {c for c in levels[t] if any(v in after for v in self.successors(c, t + 1))}
        return levels

    def mdd_singles(self, cost: int) -> array:
        """The MDD's singleton levels: ``out[t]`` is the one cell of level ``t``, or -1 if it has several; empty if
        there is no MDD. All that conflict classification needs, at 4 bytes a level (a node keeps one per agent)."""
        nat = self.dom.backend.native
        out = array("i")
        if nat is not None:
            out.frombytes(nat.mdd_singles(self, cost))
            return out
        levels = self.mdd(cost)
        if levels is not None:
            out.extend(next(iter(lv)) if len(lv) == 1 else -1 for lv in levels)
        return out
