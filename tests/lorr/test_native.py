"""The native LoRR parts against their Python references: distance tables (C++ BFS vs scipy) and the rotation
PIBT (NativeRotationPIBT vs RotationPIBT: identical actions at every step of whole runs)."""

from __future__ import annotations

import numpy as np
import pytest

from mrsched.lorr.distances import DistanceCache, native_module
from mrsched.lorr.grid import Grid
from mrsched.lorr.pibt import NativeRotationPIBT, RotationPIBT
from mrsched.lorr.rules import advance, first_violation

pytestmark = pytest.mark.skipif(native_module() is None, reason="native extension not built")


def random_grid(rows: int, cols: int, density: float, seed: int) -> Grid:
    rng = np.random.default_rng(seed)
    return Grid.from_passable(rows, cols, rng.random(rows * cols) >= density)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_native_tables_equal_scipy_tables(seed: int) -> None:
    g = random_grid(17, 23, 0.3, seed)  # obstacles cut off some cells: unreachable entries too
    a = DistanceCache(g, capacity=5, native=True)
    b = DistanceCache(g, capacity=5, native=False)
    rng = np.random.default_rng(seed)
    for goals in (rng.integers(0, g.n_nodes, size=k) for k in (1, 4, 5, 3, 5)):
        sa, sb = a.slots(goals), b.slots(goals)
        assert np.array_equal(a.tables[sa], b.tables[sb])
    assert a.computed == b.computed > 5  # the same evictions


@pytest.mark.parametrize("seed,n,density", [(0, 12, 0.15), (1, 40, 0.2), (2, 90, 0.1), (3, 60, 0.3)])
def test_native_pibt_gives_the_references_actions(seed: int, n: int, density: float) -> None:
    g = random_grid(14, 16, density, seed)
    rng = np.random.default_rng(seed)
    n = min(n, g.n_nodes // 2)
    nodes = rng.choice(g.n_nodes, size=n, replace=False).astype(np.int64)
    heads = rng.integers(0, 4, size=n).astype(np.int8)
    goals = rng.integers(0, g.n_nodes, size=n).astype(np.int64)
    goals[rng.random(n) < 0.1] = -1  # some robots without a task
    cache = DistanceCache(g, 4 * n + 8)
    ref, nat = RotationPIBT(g, cache, n, seed=seed), NativeRotationPIBT(g, cache, n, seed=seed)
    moved = 0
    for _ in range(150):
        a, b = ref.plan(nodes, heads, goals), nat.plan(nodes, heads, goals)
        assert a.dtype == b.dtype and np.array_equal(a, b)
        nxt, heads = advance(g.nbr, nodes, heads, a)
        assert first_violation(nodes, nxt, g.n_nodes) is None
        moved += int((nxt != nodes).sum())
        nodes = nxt
        done = nodes == goals
        goals[done] = rng.integers(0, g.n_nodes, size=int(done.sum()))
    assert moved > 10 * n  # the robots did move: the comparison covered real steps


def test_native_pibt_refuses_bad_candidates() -> None:
    g = random_grid(5, 5, 0.0, 0)
    mod = native_module()
    cand = np.zeros((1, 5), dtype=np.int64)
    cand[0, 0] = 7
    with pytest.raises(ValueError, match="candidates"):
        mod.lorr_pibt_actions(g.nbr, np.array([0]), np.array([0]), cand, cand, np.array([0]))
