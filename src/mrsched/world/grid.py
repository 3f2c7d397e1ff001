"""A 4-connected occupancy grid with flat integer cells and cached BFS distance tables."""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import numpy as np

from mrsched.types import Cell

UNREACHABLE = np.iinfo(np.int32).max
#: Memory the distance tables of one grid may hold (at least 64 tables are kept whatever the map's size).
DIST_CACHE_BYTES = 512 * 2**20


class Grid:
    """Free/blocked cells of a ``height × width`` map; cell = row * width + col.

    ``neighbors[c]`` lists the free 4-neighbours of free cell ``c`` (empty for blocked cells).
    ``dist(goal)`` is a BFS table (int32, ``UNREACHABLE`` where unreachable), computed once per goal.
    """

    __slots__ = ("width", "height", "free", "neighbors", "_dist", "_csr", "_fcsr")

    def __init__(self, free: np.ndarray) -> None:
        free = np.asarray(free, dtype=bool)
        if free.ndim != 2 or free.size == 0:
            raise ValueError("grid must be a non-empty 2-D array")
        self.height, self.width = free.shape
        self.free = free.reshape(-1).copy()
        w, h = self.width, self.height
        nbrs: list[tuple[int, ...]] = []
        fr = self.free
        for c in range(w * h):
            if not fr[c]:
                nbrs.append(())
                continue
            r, q = divmod(c, w)
            out = []
            if r > 0 and fr[c - w]:
                out.append(c - w)
            if q + 1 < w and fr[c + 1]:
                out.append(c + 1)
            if r + 1 < h and fr[c + w]:
                out.append(c + w)
            if q > 0 and fr[c - 1]:
                out.append(c - 1)
            nbrs.append(tuple(out))
        self.neighbors: list[tuple[int, ...]] = nbrs
        self._dist: OrderedDict[Cell, np.ndarray] = OrderedDict()
        self._csr = None
        self._fcsr = None

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def from_lines(cls, lines: list[str], blocked: str = "@OTW") -> Grid:
        """Build from text rows; characters in ``blocked`` are obstacles, anything else is free."""
        if not lines:
            raise ValueError("map has no rows")
        width = len(lines[0])
        if any(len(row) != width for row in lines):
            raise ValueError("map rows have different lengths")
        arr = np.array([[ch not in blocked for ch in row] for row in lines], dtype=bool)
        return cls(arr)

    # --- coordinates ----------------------------------------------------------------------------
    @property
    def size(self) -> int:
        return self.width * self.height

    def cell(self, row: int, col: int) -> Cell:
        return row * self.width + col

    def rc(self, cell: Cell) -> tuple[int, int]:
        return divmod(cell, self.width)

    def xy(self, cell: Cell) -> tuple[int, int]:
        """MovingAI/visualiser coordinates ``(x, y) = (col, row)``."""
        r, c = divmod(cell, self.width)
        return c, r

    def in_bounds(self, row: int, col: int) -> bool:
        return 0 <= row < self.height and 0 <= col < self.width

    def is_free(self, cell: Cell) -> bool:
        return 0 <= cell < self.size and bool(self.free[cell])

    def adjacent(self, a: Cell, b: Cell) -> bool:
        return b in self.neighbors[a]

    # --- distances ------------------------------------------------------------------------------
    def dist(self, goal: Cell) -> np.ndarray:
        """Shortest 4-connected distance from every cell to ``goal`` (a compiled BFS, scipy.csgraph), cached:
        the least recently used tables beyond ``DIST_CACHE_BYTES`` are dropped (and recomputed if asked again)."""
        cache = self._dist
        table = cache.get(goal)
        if table is not None:
            cache.move_to_end(goal)
            return table
        if self.free[goal]:
            from scipy.sparse.csgraph import shortest_path

            d = shortest_path(self._search_graph(), directed=True, unweighted=True, indices=goal)
            table = np.where(np.isinf(d), UNREACHABLE, d).astype(np.int32)
        else:
            table = np.full(self.size, UNREACHABLE, dtype=np.int32)
        table.setflags(write=False)
        cache[goal] = table
        while len(cache) > max(64, DIST_CACHE_BYTES // (4 * self.size)):
            cache.popitem(last=False)
        return table

    def cached_dist(self, goal: Cell) -> np.ndarray | None:
        """``dist(goal)`` if that table is in the cache now, else None (nothing is computed)."""
        return self._dist.get(goal)

    def _search_graph(self) -> Any:
        """The adjacency as float64 CSR (what scipy's searches take without converting it on every call)."""
        if self._fcsr is None:
            self._fcsr = self.graph().astype(np.float64)
        return self._fcsr

    def graph(self) -> Any:
        """The 4-neighbour adjacency as a scipy sparse matrix, built once (the BFS of :meth:`dist` and the
        planners' tables around obstacles use it)."""
        if self._csr is None:
            from scipy.sparse import csr_matrix

            rows = [c for c, nb in enumerate(self.neighbors) for _ in nb]
            cols = [v for nb in self.neighbors for v in nb]
            self._csr = csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(self.size, self.size))
        return self._csr

    def distance(self, a: Cell, b: Cell) -> int:
        return int(self.dist(b)[a])

    def reachable(self, a: Cell, b: Cell) -> bool:
        return self.dist(b)[a] != UNREACHABLE

    def path(self, a: Cell, b: Cell) -> list[Cell]:
        """Cells from ``a`` to ``b`` inclusive along a shortest path, down ``dist(b)`` (lowest-index tie-break).

        Raises ValueError if ``b`` is unreachable from ``a``.
        """
        table = self.dist(b)
        if table[a] == UNREACHABLE:
            raise ValueError(f"cell {b} is unreachable from cell {a}")
        out = [a]
        c = a
        while c != b:
            c = min(self.neighbors[c], key=lambda n: (table[n], n))
            out.append(c)
        return out
