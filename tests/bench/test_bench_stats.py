"""Statistics and grid parsing of the benchmark, checked against scipy computed independently."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from mrsched.bench.grid import make_grid, parse_scheduler, parse_seeds
from mrsched.bench.stats import paired, t_interval
from mrsched.errors import InputError


def test_t_interval_matches_scipy():
    x = np.array([4733.1, 4990.9, 4657.8, 4502.4, 4869.1, 4715.5])
    iv = t_interval(x)
    lo, hi = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
    assert iv.mean == pytest.approx(x.mean())
    assert (iv.low, iv.high) == pytest.approx((lo, hi))
    assert iv.n == 6


def test_t_interval_single_value_has_no_interval():
    iv = t_interval([3.0])
    assert iv.mean == 3.0 and math.isnan(iv.low) and math.isnan(iv.high)


def test_paired_matches_scipy():
    rng = np.random.default_rng(7)
    b = rng.normal(5000, 200, size=10)
    a = b - rng.normal(100, 80, size=10)
    r = paired(a, b)
    tt = stats.ttest_rel(a, b)
    assert r.t == pytest.approx(tt.statistic)
    assert r.p_t == pytest.approx(tt.pvalue)
    assert r.p_wilcoxon == pytest.approx(stats.wilcoxon(a - b).pvalue)
    d = a - b
    lo, hi = stats.t.interval(0.95, 9, loc=d.mean(), scale=stats.sem(d))
    assert (r.diff.mean, r.diff.low, r.diff.high) == pytest.approx((d.mean(), lo, hi))
    assert r.wins == int(np.sum(a < b))


def test_paired_identical_samples_have_no_test():
    r = paired([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    assert r.diff.mean == 0.0 and math.isnan(r.p_t) and math.isnan(r.p_wilcoxon) and r.wins == 0


@pytest.mark.parametrize(("text", "seeds"), [("0-9", list(range(10))), ("3", [3]), ("0,2,5-7", [0, 2, 5, 6, 7]),
                                             ("4, 1-2,2", [1, 2, 4])])
def test_parse_seeds(text, seeds):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["", "9-0", "a", "-1", "1-", "1.5", "0,,3"])
def test_parse_seeds_rejects(text):
    with pytest.raises(InputError):
        parse_seeds(text)


def test_scheduler_spec_with_options():
    spec = parse_scheduler("rate-monotonic")
    assert (spec.label, spec.name, spec.options) == ("rm", "rm", ())
    spec = parse_scheduler("darts:discount=0.95:epsilon=0.05")
    assert spec.name == "darts" and spec.options_dict == {"discount": "0.95", "epsilon": "0.05"}
    assert spec.label == "darts:discount=0.95:epsilon=0.05"


def test_grid_keeps_commas_inside_option_values():
    grid = make_grid(planners="astar", schedulers="fcfs,darts:prior=2,3,mi", seeds="0", tasks=5)
    assert [s.label for s in grid.schedulers] == ["fcfs", "darts:prior=2,3", "mi"]
    assert len(grid.runs()) == 3


@pytest.mark.parametrize("kwargs", [
    {"planners": "astar,nope"}, {"schedulers": "fcfs,nope"}, {"schedulers": "darts:bogus=1"},
    {"schedulers": "darts:discount=abc"}, {"schedulers": "darts:discount"}, {"tasks": 0}, {"seeds": "5-2"},
    {"scenario": "no-such-scenario"},
])
def test_grid_rejects_bad_input(kwargs):
    with pytest.raises(InputError):
        make_grid(**{"planners": "astar", **kwargs})
