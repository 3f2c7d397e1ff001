"""A bounded, shared cache of distance tables, one per goal node: ``table[v]`` = steps from node ``v`` to the goal
on the grid (rotations not counted), ``UNREACHABLE`` where it cannot be reached and at the sentinel node.

No table is built at setup; a goal's table is computed the first time it is asked for (breadth-first over the
grid's neighbour table, in C++ straight into the cache's rows when the native extension is built, else by
``scipy.sparse.csgraph``, many goals per call) and the least recently used table is dropped when the cache is
full. The tables sit in one uint16 array allocated once, so a per-step lookup for every robot is one gather.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from scipy.sparse.csgraph import dijkstra

from mrsched.lorr.grid import Grid

UNREACHABLE = np.iinfo(np.uint16).max
BATCH = 256  # goals per search call (bounds the float64 scratch to BATCH x N)


def native_module():
    """The native extension if it is built, fresh and has the LoRR functions; else None (the scipy/Python path)."""
    from mrsched.planning import engine

    mod = engine.module()
    return mod if mod is not None and hasattr(mod, "lorr_bfs_tables") else None


class DistanceCache:
    def __init__(self, grid: Grid, capacity: int, *, native: bool | None = None) -> None:
        """``native``: breadth-first searches in C++ (None: when the extension is built)."""
        if capacity < 1:
            raise ValueError("capacity must be at least 1")
        self._native = native_module() if native is not False else None
        if native and self._native is None:
            raise RuntimeError("the native extension is not built")
        self.grid = grid
        self.capacity = int(capacity)
        # all rows at once, uninitialised: the memory is taken from the system only as rows are written
        self.tables = np.empty((self.capacity, grid.n_nodes + 1), dtype=np.uint16)
        self.slot_of: OrderedDict[int, int] = OrderedDict()  # goal node -> row, least recently used first
        self.computed = 0  # tables computed so far (misses)

    @property
    def nbytes(self) -> int:
        """Bytes of the rows in use."""
        return len(self.slot_of) * int(self.tables.shape[1]) * self.tables.itemsize

    def slots(self, goals: np.ndarray) -> np.ndarray:
        """The table row of each goal node (computing the missing ones); rows stay valid until the next call."""
        goals = np.asarray(goals, dtype=np.int64)
        uniq = np.unique(goals)
        if uniq.size > self.capacity:
            raise ValueError(f"{uniq.size} distinct goals at once but the cache holds {self.capacity}")
        have = self.slot_of
        missing = [g for g in uniq.tolist() if g not in have]
        for g in uniq.tolist():
            if g in have:
                have.move_to_end(g)
        if missing:
            self._fill(missing)
        lut = {g: have[g] for g in uniq.tolist()}
        return np.fromiter((lut[g] for g in goals.tolist()), dtype=np.int64, count=goals.size)

    def slot(self, goal: int) -> int:
        return int(self.slots(np.array([goal]))[0])

    def table(self, goal: int) -> np.ndarray:
        row = self.slot(goal)  # first: computing it may replace self.tables
        return self.tables[row]

    def _fill(self, missing: list[int]) -> None:
        have = self.slot_of
        free_rows = list(range(len(have), min(self.capacity, len(have) + len(missing))))
        rows: list[int] = []
        for g in missing:
            if len(rows) < len(free_rows):
                rows.append(free_rows[len(rows)])
            else:  # evict the least recently used goal that is not asked for now
                old, row = next(iter(have.items()))
                del have[old]
                rows.append(row)
            have[g] = rows[-1]
        if self._native is not None:
            self._native.lorr_bfs_tables(self.grid.nbr, np.asarray(missing, dtype=np.int64), self.tables,
                                         np.asarray(rows, dtype=np.int64))
            self.computed += len(missing)
            return
        for k in range(0, len(missing), BATCH):
            chunk = missing[k:k + BATCH]
            d = dijkstra(self.grid.graph, directed=False, indices=chunk, unweighted=True)
            d = np.atleast_2d(d)
            d[~np.isfinite(d)] = UNREACHABLE
            target = self.tables[rows[k:k + BATCH]]
            target[:, :-1] = np.minimum(d, UNREACHABLE)
            target[:, -1] = UNREACHABLE
            self.tables[rows[k:k + BATCH]] = target
        self.computed += len(missing)
