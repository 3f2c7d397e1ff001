"""The paper scenario's operating point: FCFS + A* over 200 tasks within ±15 % of the paper's averages."""

from __future__ import annotations

import statistics

from mrsched.sim import SimConfig, run

PAPER_COMPLETION = 36982.85 / 200  # Table II, FCFS, A*
PAPER_WAITING = 15293.10 / 200  # Table III, FCFS, A*


def test_fcfs_astar_lands_near_the_paper_averages():
    runs = [run(SimConfig(tasks=200, seed=s)).summary for s in range(10)]
    c = statistics.mean(r["mean_completion_s"] for r in runs)
    w = statistics.mean(r["mean_waiting_s"] for r in runs)
    assert abs(c / PAPER_COMPLETION - 1) <= 0.15, c
    assert abs(w / PAPER_WAITING - 1) <= 0.15, w
