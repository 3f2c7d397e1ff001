"""The offline bound (docs/design.md §7): equal to brute force on small instances, never above a run's value."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mrsched.bench.bound import drop_bound, greedy_cost, percent_above, run_bound
from mrsched.sim import SimConfig, run
from mrsched.sim.metrics import task_row

P = 55.0


def brute_force(release, weight, p=P):
    """Every service order, each served as early as possible (optimal for its order)."""
    idx = range(len(release))
    return min(greedy_cost(order, release, weight, p) for order in itertools.permutations(idx))


def instance(rng, n, weights):
    release = sorted(float(x) for x in rng.integers(0, 4 * 55, size=n))
    weight = [float(x) for x in rng.choice(weights, size=n)]
    return release, weight


@pytest.mark.parametrize("method", ["milp", "chains"])
def test_bound_equals_brute_force_on_small_instances(method):
    rng = np.random.default_rng(7)
    checked_nontrivial = 0
    for case in range(40):
        n = int(rng.integers(2, 8))
        weights = [0.3, 0.1, 0.05, 0.5] if case % 2 else list(rng.uniform(0.01, 1.0, size=6))
        release, weight = instance(rng, n, weights)
        best = brute_force(release, weight)
        b = drop_bound(release, weight, P, method=method)
        assert b.exact
        assert b.value == pytest.approx(best, abs=1e-6), (release, weight)
        fcfs = greedy_cost(sorted(range(n), key=lambda k: (release[k], k)), release, weight, P)
        checked_nontrivial += best < fcfs - 1e-9
    assert checked_nontrivial >= 5  # the optimum often beats serving in arrival order


def test_idling_for_a_heavy_job_is_found():
    # serving the light job at once costs the heavy one 54 s; idling 1 s for the heavy one costs 56 × 0.01
    b = drop_bound([0.0, 1.0], [0.01, 1.0], P, method="milp")
    assert b.value == pytest.approx(0.56)
    assert drop_bound([0.0, 1.0], [0.01, 1.0], P).value == pytest.approx(0.56)


def test_blocks_that_would_overlap_are_solved_together():
    # two FCFS blocks; the optimum of the first ends after the second block's first arrival
    release, weight = [0.0, 1.0, 56.5], [0.01, 1.0, 1.0]
    assert drop_bound(release, weight, P).value == pytest.approx(brute_force(release, weight))


def test_milp_time_limit_gives_a_valid_lower_bound():
    rng = np.random.default_rng(3)
    release, weight = instance(rng, 7, list(rng.uniform(0.01, 1.0, size=7)))
    b = drop_bound(release, weight, P, method="milp", time_limit_s=1e-6)
    assert b.value <= brute_force(release, weight) + 1e-6
    if not b.exact:
        assert b.value >= 0.0


def test_percent_above():
    assert percent_above(150.0, 100.0) == pytest.approx(50.0)
    assert percent_above(0.0, 0.0) == 0.0


@pytest.mark.parametrize("scheduler", ["fcfs", "rm", "mi", "darts", "oracle"])
def test_bound_never_above_a_schedulers_value(scheduler):
    res = run(SimConfig(scheduler=scheduler, tasks=60, seed=4))
    rows = [task_row(r) for r in res.records]
    bound = run_bound(rows, 55.0)
    assert bound.exact
    for d in bound.drops:
        value = sum(r["waiting_s"] * r["p_pickup"] for r in rows if r["drop"] == f"D{d.drop + 1}")
        assert d.value <= value + 1e-6
    assert bound.value <= res.summary["dapi"] + 1e-3
    assert sum(d.jobs for d in bound.drops) == 60
