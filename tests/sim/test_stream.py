"""The task stream: seeded, and its empirical frequencies match p and Table I."""

from __future__ import annotations

import numpy as np
from scipy import stats

from mrsched.tasks.stream import generate_tasks
from mrsched.world.builtin import PAPER_DROP_TABLE, PAPER_P, paper_scenario, paper_shift_scenario


def test_pickup_and_drop_frequencies_match_p_and_table_i():
    sc = paper_scenario()
    tasks = generate_tasks(sc, 40_000, np.random.default_rng(12345))
    picks = np.bincount([t.pickup for t in tasks], minlength=5)
    _, p_val = stats.chisquare(picks, np.array(PAPER_P) * len(tasks))
    assert p_val > 0.001, (picks, p_val)
    for i, row in enumerate(PAPER_DROP_TABLE):
        drops = np.bincount([t.drop for t in tasks if t.pickup == i], minlength=3)
        _, p_val = stats.chisquare(drops, np.array(row) * drops.sum())
        assert p_val > 0.001, (i, drops, p_val)


def test_frequency_test_detects_a_wrong_distribution():
    """The test above can fail: the same check rejects a stream drawn with other probabilities."""
    sc = paper_shift_scenario()
    tasks = generate_tasks(sc, 40_000, np.random.default_rng(12345))[sc.shift.after_tasks:]
    picks = np.bincount([t.pickup for t in tasks], minlength=5)
    _, p_val = stats.chisquare(picks, np.array(PAPER_P) * len(tasks))
    assert p_val < 1e-6


def test_poisson_arrivals_have_the_scenario_rate():
    sc = paper_scenario()
    tasks = generate_tasks(sc, 20_000, np.random.default_rng(5))
    gaps = np.diff([0.0] + [t.created_s for t in tasks])
    assert abs(gaps.mean() - 1 / sc.arrival_rate_per_s) < 0.03 / sc.arrival_rate_per_s
    # Exponential gaps: a KS test against the exponential with the scenario's rate.
    assert stats.kstest(gaps, "expon", args=(0, 1 / sc.arrival_rate_per_s)).pvalue > 0.001


def test_same_seed_same_stream():
    sc = paper_scenario()
    a = generate_tasks(sc, 300, np.random.default_rng(9))
    b = generate_tasks(sc, 300, np.random.default_rng(9))
    assert a == b
