"""Grid distances without full-map tables: one exact point-to-point distance by a bounded breadth-first search.

A full table (:meth:`Grid.dist`) costs a search of the whole map; most figures the simulator needs are one
distance between two cells that are near each other (a robot's parking cell and its loading cell, a robot's
cell and its goal). :func:`point_distance` searches only as far as it must: a breadth-first search in C
(``scipy.sparse.csgraph``) cut at a distance limit that starts at the Manhattan distance and doubles until the
target is reached or the search has run out of cells. The result is exact, the cost is that of the cells within
the distance found.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from scipy.sparse.csgraph import dijkstra

from mrsched.types import Cell
from mrsched.world.grid import UNREACHABLE, Grid

_CSR: OrderedDict[int, tuple[Grid, object]] = OrderedDict()  # a few grids' search graphs, by id


def search_graph(grid: Grid):
    """The grid's adjacency as float64 CSR, built once per grid (scipy's searches take it without a copy)."""
    hit = _CSR.get(id(grid))
    if hit is not None and hit[0] is grid:
        _CSR.move_to_end(id(grid))
        return hit[1]
    csr = grid.graph().astype(np.float64)
    _CSR[id(grid)] = (grid, csr)
    while len(_CSR) > 4:
        _CSR.popitem(last=False)
    return csr


def point_distance(grid: Grid, a: Cell, b: Cell) -> int:
    """Shortest 4-connected distance from ``a`` to ``b`` (``UNREACHABLE`` if there is no way), exact."""
    if a == b:
        return 0 if grid.free[a] else UNREACHABLE
    if not (grid.free[a] and grid.free[b]):
        return UNREACHABLE
    (ra, ca), (rb, cb) = grid.rc(a), grid.rc(b)
    limit = abs(ra - rb) + abs(ca - cb) + 8
    csr = search_graph(grid)
    while True:
        d = dijkstra(csr, directed=True, unweighted=True, indices=a, limit=limit)
        v = d[b]
        if np.isfinite(v):
            return int(v)
        if limit >= grid.size or d[np.isfinite(d)].max() < limit - 1:  # every reachable cell seen: no way
            return UNREACHABLE
        limit *= 2
