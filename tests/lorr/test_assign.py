"""The pruned min-cost assignment (assign.assign) against the full one."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import mrsched.lorr.assign as A


@pytest.mark.parametrize("seed", range(4))
def test_pruned_assignment_is_exact_when_each_row_keeps_enough_columns(seed, monkeypatch) -> None:
    rng = np.random.default_rng(seed)
    cost = rng.integers(0, 50, size=(30, 900)).astype(np.int64)
    monkeypatch.setattr(A, "PRUNE_ABOVE", 100)
    monkeypatch.setattr(A, "PRUNE_K", 30)  # >= rows: the theorem's case, but the shortcut is skipped then
    r0, c0 = linear_sum_assignment(cost)
    r1, c1 = A.assign(cost)
    assert cost[r1, c1].sum() == cost[r0, c0].sum()
    monkeypatch.setattr(A, "PRUNE_K", 8)  # pruned for real: still every row assigned, distinct columns
    r2, c2 = A.assign(cost)
    assert len(r2) == 30 and len(set(c2.tolist())) == 30
    assert cost[r2, c2].sum() >= cost[r0, c0].sum()


def test_crowded_rows_widen_the_union_so_every_row_is_assigned(monkeypatch) -> None:
    # every robot's cheapest tasks are the same few columns: the union must grow past them
    cost = np.tile(np.arange(2000, dtype=np.int64), (200, 1))
    monkeypatch.setattr(A, "PRUNE_ABOVE", 100)
    monkeypatch.setattr(A, "PRUNE_K", 16)
    rows, cols = A.assign(cost)
    assert len(rows) == 200 and len(set(cols.tolist())) == 200
    assert cost[rows, cols].sum() == sum(range(200))  # the 200 cheapest columns: optimal here
