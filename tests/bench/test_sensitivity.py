"""Sensitivity points (paired Δ per sweep value vs measured ρ) and the minimum detectable effect."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from mrsched.bench.sensitivity import markdown, plot_deltas, sweep_deltas, utilisation
from mrsched.bench.stats import detectable_effect, paired

KEY = "task.arrival_rate_per_s"


def frames():
    rows, tasks = [], []
    for value, busy_d1 in ((0.02, 2), (0.03, 4)):
        for seed in range(4):
            for sched, dapi in (("darts", 100.0 + seed), ("fcfs", 130.0 + 2 * seed + 10 * (value == 0.03))):
                rows.append({"planner": "astar", "scheduler": sched, "seed": seed, KEY: value, "dapi": dapi,
                             "makespan_s": 1000.0})
                for k in range(busy_d1):  # D1: busy_d1 transfers of 55 s; D2: one
                    tasks.append({"planner": "astar", "scheduler": sched, "seed": seed, KEY: value, "drop": "D1",
                                  "transfer_start_s": 100.0 * k, "transfer_end_s": 100.0 * k + 55})
                tasks.append({"planner": "astar", "scheduler": sched, "seed": seed, KEY: value, "drop": "D2",
                              "transfer_start_s": 0.0, "transfer_end_s": 55.0})
    return pd.DataFrame(rows), pd.DataFrame(tasks)


def test_utilisation_is_the_busiest_drop_points_share_of_the_makespan():
    summary, tasks = frames()
    u = utilisation(tasks, summary, KEY)
    assert set(u["busiest_drop"]) == {"D1"}
    assert sorted(set(u["rho"].round(3))) == [0.11, 0.22]


def test_sweep_deltas_pair_by_seed_within_each_value(tmp_path):
    summary, tasks = frames()
    pts = sweep_deltas(summary, tasks, KEY)
    assert list(pts["value"]) == [0.02, 0.03] and set(pts["baseline"]) == {"fcfs"}
    low = pts[pts["value"] == 0.02].iloc[0]
    # darts − fcfs per seed: (100 + s) − (130 + 2 s) = −30 − s, s = 0..3
    assert low["delta"] == pytest.approx(-31.5)
    assert low["wins"] == 4 and low["n"] == 4 and low["rho"] == pytest.approx(0.11)
    assert pts.iloc[1]["delta"] == pytest.approx(-41.5)
    png = plot_deltas({"λ": pts}, tmp_path / "d.png")
    assert png.stat().st_size > 5000
    assert "| 0.02 | 0.110 | fcfs |" in markdown({"λ": pts})


def test_detectable_effect_matches_the_t_formula_and_the_paired_result():
    d = np.array([-3.0, -1.0, -4.0, -2.0, 0.5, -2.5])
    n = d.size
    want = (stats.t.ppf(0.975, n - 1) + stats.t.ppf(0.8, n - 1)) * d.std(ddof=1) / math.sqrt(n)
    assert detectable_effect(d) == pytest.approx(want)
    assert paired(d, np.zeros(n)).mde == pytest.approx(want)
    assert math.isnan(detectable_effect([1.0]))
    # four times the seeds halve it for the same spread (up to the t quantiles)
    assert detectable_effect(np.tile(d, 4)) < 0.55 * detectable_effect(d)
