"""Explicit search spaces: a grid domain (static obstacles, distance tables) and one agent's constraints.

Every low-level search gets an :class:`AgentSpace` built for one agent and one set of constraints; nothing is
mutated between calls (unlike libMultiRobotPlanning's ``setLowLevelContext``), so searches are re-entrant.

Encodings (ints only, for speed): a space-time vertex is ``t * n + cell``; a move ``u -> v`` arriving at
time ``t`` is ``(t * n + u) * n + v``, with ``n`` the number of grid cells.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

from mrsched.types import Cell
from mrsched.world.grid import Grid

INF = 1 << 60


class Domain:
    """A grid with extra permanently blocked cells, free 4-neighbours and cached BFS distances (lists)."""

    __slots__ = ("grid", "n", "width", "obstacles", "neighbors", "_dist")

    def __init__(self, grid: Grid, obstacles: Iterable[Cell] = ()) -> None:
        self.grid = grid
        self.n = grid.size
        self.width = grid.width
        self.obstacles = frozenset(obstacles)
        obs = self.obstacles
        if obs:
            self.neighbors = [tuple(v for v in nb if v not in obs) for nb in grid.neighbors]
        else:
            self.neighbors = grid.neighbors
        self._dist: dict[Cell, list[int]] = {}

    def is_free(self, c: Cell) -> bool:
        return 0 <= c < self.n and bool(self.grid.free[c]) and c not in self.obstacles

    def dist(self, goal: Cell) -> list[int]:
        """Shortest 4-connected distance to ``goal`` avoiding obstacles (``INF`` where unreachable)."""
        table = self._dist.get(goal)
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


class Constraints:
    """One agent's negative constraints, persistent (a child shares its parent's and adds one).

    ``vertex``: space-time vertices the agent may not occupy; ``edge``: moves it may not make;
    ``block_from[cell] = t``: the agent may not be at ``cell`` at any time ``>= t`` (target reasoning);
    ``min_arrival``: the agent's last arrival at its goal must be at time ``>= min_arrival`` (a length
    constraint: it may pass its goal earlier, but not rest there for good before then).
    """

    __slots__ = ("vertex", "edge", "block_from", "min_arrival")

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

    def with_vertex(self, key: int) -> Constraints:
        return Constraints(self.vertex | {key}, self.edge, self.block_from, self.min_arrival)

    def with_edge(self, key: int) -> Constraints:
        return Constraints(self.vertex, self.edge | {key}, self.block_from, self.min_arrival)

    def with_block(self, cell: Cell, t: int) -> Constraints:
        bf = dict(self.block_from)
        bf[cell] = min(t, bf.get(cell, INF))
        return Constraints(self.vertex, self.edge, bf, self.min_arrival)

    def with_min_arrival(self, t: int) -> Constraints:
        return Constraints(self.vertex, self.edge, self.block_from, max(t, self.min_arrival))


EMPTY = Constraints()


class AgentSpace:
    """The space-time search space of one agent: start, goal, heuristic table and constraints.

    ``goal_min_t`` is the earliest time the agent may arrive at its goal for good (one past the last vertex
    constraint on the goal, or the length constraint); ``t_static`` is a time after which no constraint
    applies, so states ``(cell, t >= t_static)`` are equivalent and the space is finite (an exhausted search
    means infeasible).
    """

    __slots__ = ("dom", "start", "goal", "h", "cons", "goal_min_t", "t_static")

    def __init__(self, dom: Domain, start: Cell, goal: Cell, cons: Constraints = EMPTY) -> None:
        self.dom = dom
        self.start = start
        self.goal = goal
        self.h = dom.dist(goal)
        self.cons = cons
        n = dom.n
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

    def valid_path(self, path: list[Cell]) -> bool:
        """Whether ``path`` satisfies this space's constraints and moves (used by tests and assertions)."""
        n = self.dom.n
        cons = self.cons
        if not path or path[0] != self.start or path[-1] != self.goal:
            return False
        if len(path) - 1 < self.goal_min_t:
            return False
        nb = self.dom.neighbors
        for t in range(1, len(path)):
            u, v = path[t - 1], path[t]
            if v != u and v not in nb[u]:
                return False
            if t * n + v in cons.vertex or (t * n + u) * n + v in cons.edge:
                return False
            if cons.block_from.get(v, INF) <= t:
                return False
        return cons.block_from.get(self.goal, INF) == INF
