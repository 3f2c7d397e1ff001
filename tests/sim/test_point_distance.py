"""The bounded point-to-point search the simulator uses instead of per-robot tables: exact, on any grid."""

from __future__ import annotations

import numpy as np

from mrsched.planning.distances import point_distance
from mrsched.world.grid import UNREACHABLE, Grid


def test_point_distance_equals_the_full_table_including_unreachable_cells():
    rng = np.random.default_rng(4)
    for trial in range(12):
        g = Grid(rng.random((int(rng.integers(3, 30)), int(rng.integers(3, 30)))) > (0.1 + 0.03 * trial))
        free = [c for c in range(g.size) if g.free[c]]
        for _ in range(30):
            a, b = (int(v) for v in rng.choice(free, 2))
            assert point_distance(g, a, b) == int(g.dist(b)[a]), (trial, a, b)
    walled = Grid.from_lines(["..@..", "..@..", "..@.."])
    assert point_distance(walled, 0, 4) == UNREACHABLE and walled.dist(4)[0] == UNREACHABLE
    assert point_distance(walled, 0, 2) == UNREACHABLE  # into a wall
