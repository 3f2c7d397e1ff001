"""The map's free cells as nodes ``0..N-1``, a neighbour table per heading and the graph for distance searches.

Headings follow the start kit: 0 east, 1 south, 2 west, 3 north (clockwise). Node ``N`` is a sentinel: the
neighbour of a node across a wall or the map's edge, and its own neighbour in every heading.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from mrsched.lorr.problem import Problem

HEADINGS = "ESWN"  # index = heading code


@dataclass(frozen=True)
class Grid:
    rows: int
    cols: int
    node_of: np.ndarray  # int32 per cell: its node, -1 for an obstacle
    cell_of: np.ndarray  # int64 per node: its cell
    nbr: np.ndarray  # int32 (N + 1, 4): the node one step in each heading, N where blocked
    graph: sp.csr_matrix  # N x N adjacency (unweighted, symmetric)

    @property
    def n_nodes(self) -> int:
        return int(self.cell_of.size)

    @classmethod
    def of(cls, problem: Problem) -> Grid:
        return cls.from_passable(problem.rows, problem.cols, problem.passable)

    @classmethod
    def from_passable(cls, rows: int, cols: int, passable: np.ndarray) -> Grid:
        cell_of = np.flatnonzero(passable).astype(np.int64)
        n = cell_of.size
        node_of = np.full(rows * cols, -1, dtype=np.int32)
        node_of[cell_of] = np.arange(n, dtype=np.int32)
        r, c = np.divmod(cell_of, cols)
        nbr = np.full((n + 1, 4), n, dtype=np.int32)
        for h, (dr, dc) in enumerate(((0, 1), (1, 0), (0, -1), (-1, 0))):
            rr, cc = r + dr, c + dc
            ok = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
            to = np.full(n, -1, dtype=np.int64)
            to[ok] = node_of[rr[ok] * cols + cc[ok]]
            ok &= to >= 0
            nbr[:n][ok, h] = to[ok]
        src = np.repeat(np.arange(n), 4)
        dst = nbr[:n].ravel()
        keep = dst < n
        graph = sp.csr_matrix((np.ones(int(keep.sum()), dtype=np.int8), (src[keep], dst[keep])), shape=(n, n))
        return cls(rows=rows, cols=cols, node_of=node_of, cell_of=cell_of, nbr=nbr, graph=graph)

    def nodes(self, cells) -> np.ndarray:
        return self.node_of[np.asarray(cells, dtype=np.int64)]
