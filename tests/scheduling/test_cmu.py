"""The cμ rule (issue 23): picks the largest c·μ on hand-built queues, learns c and μ from events, runs end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers_sched import PAPER_P, paper_context, waiting

from mrsched.errors import InputError
from mrsched.scheduling import SCHEDULERS, CMuScheduler, make_scheduler
from mrsched.scheduling.base import WaitingRobot
from mrsched.types import Task


def ready(s, ctx=None):
    s.reset(ctx or paper_context(), np.random.default_rng(0))
    return s


def feed(s, allocations, t0=0.0):
    """Tell ``s`` of allocations ``(group, drop)`` one second apart."""
    for i, (g, j) in enumerate(allocations):
        s.on_task_allocated(Task(i, t0 + i, g, j), g, t0 + i)


def test_registered_with_its_options():
    assert "cmu" in SCHEDULERS
    assert isinstance(make_scheduler("cmu"), CMuScheduler)
    with pytest.raises(InputError, match="takes no option"):
        make_scheduler("cmu", epsilon="0.1")
    with pytest.raises(InputError, match="scope"):
        make_scheduler("cmu", scope="everywhere")
    with pytest.raises(InputError, match="prior"):
        make_scheduler("cmu", prior="0")
    with pytest.raises(InputError, match="true_p"):
        make_scheduler("cmu", known="1")
    with pytest.raises(InputError, match="scope=drop"):
        make_scheduler("cmu", known="1", scope="drop", true_p=PAPER_P)


def test_known_serves_the_largest_p_first_ties_fcfs():
    ctx = paper_context()
    s = ready(make_scheduler("cmu", known="1", true_p=PAPER_P), ctx)
    # Ψ1 (p 0.3), Ψ3 (0.05), Ψ5 (0.5) waiting: Ψ5 first although it came last
    assert s.choose(0, waiting(ctx, (0, 0.0), (8, 1.0), (16, 2.0)), 3.0).robot == 16
    # Ψ3 and Ψ4 have equal p: the earlier arrival wins, whatever the group index
    assert s.choose(0, waiting(ctx, (9, 5.0), (12, 1.0)), 6.0).robot == 12
    # equal group, equal arrival: lower robot id
    assert s.choose(0, waiting(ctx, (17, 1.0), (16, 1.0)), 6.0).robot == 16


def test_learned_c_ranks_by_observed_counts_and_ties_break_fcfs():
    ctx = paper_context()
    s = ready(make_scheduler("cmu"), ctx)
    q = waiting(ctx, (0, 2.0), (4, 1.0), (16, 3.0))  # Ψ1, Ψ2, Ψ5
    assert s.choose(0, q, 4.0).robot == 4  # no data: every c equal (the prior), so FCFS
    feed(s, [(1, 0)] * 3 + [(0, 1)] * 5)  # Ψ2 three times at D1, Ψ1 five times at D2
    assert s.choose(0, q, 5.0).robot == 0  # global: Ψ1 counted 5, Ψ2 3
    local = ready(make_scheduler("cmu", scope="drop"), ctx)
    feed(local, [(1, 0)] * 3 + [(0, 1)] * 5)
    assert local.choose(0, q, 5.0).robot == 4  # at D1 only Ψ2 was seen
    assert local.choose(1, q, 5.0).robot == 0  # at D2 only Ψ1


def test_the_index_is_c_times_mu_so_a_faster_transfer_can_outrank_a_likelier_task():
    ctx = paper_context()
    s = ready(make_scheduler("cmu"), ctx)
    feed(s, [(0, 0)] * 6 + [(4, 0)] * 4)  # ĉ(Ψ1) = 7/15 > ĉ(Ψ5) = 5/15
    t = 100.0
    for _ in range(20):  # D1 serves Ψ5 in 10 s and Ψ1 in 60 s, always with a queue behind (busy all the time)
        w = s.choose(0, [WaitingRobot(16, 4, 0.0, int(t))], t)
        assert w.group in (0, 4)
        t += 10.0
        s.choose(0, [WaitingRobot(0, 0, 0.0, int(t))], t)
        t += 60.0
    m = s.mean_transfer()
    assert m[4] == pytest.approx(10.0, rel=0.2) and m[0] == pytest.approx(60.0, rel=0.1)
    idx = s.index(0)
    assert idx[4] > idx[0]  # (5/15)/10 > (7/15)/60
    q = waiting(ctx, (0, 1.0), (16, 2.0))
    assert s.choose(0, q, t).robot == 16


def test_transfer_samples_skip_idle_gaps_overrides_and_downtime():
    ctx = paper_context()
    s = ready(make_scheduler("cmu"), ctx)
    s.choose(0, [WaitingRobot(0, 0, 0.0, 1)], 0.0)
    s.choose(0, [WaitingRobot(1, 0, 90.0, 2)], 90.0)  # arrived at an idle drop point: no sample
    assert s.snapshot()["transfer_samples"][0] == 0
    s.choose(0, [WaitingRobot(2, 0, 100.0, 3), WaitingRobot(1, 0, 50.0, 2)], 145.0)  # task 2 still waits: overridden
    assert s.snapshot()["transfer_samples"][0] == 0
    s.on_drop_status(0, False, 150.0)  # whatever D1 chose last, its transfer was interrupted
    s.choose(0, [WaitingRobot(2, 0, 100.0, 3)], 300.0)
    assert s.snapshot()["transfer_samples"][0] == 0
    s.choose(0, [WaitingRobot(3, 0, 310.0, 4)], 355.0)  # busy from 300 to 355 with someone waiting: a sample
    assert s.snapshot()["transfer_samples"][0] == 1
    assert s.snapshot()["mean_transfer_s"][0] == pytest.approx(55.0)


def test_learned_c_converges_to_the_true_probabilities():
    rng = np.random.default_rng(7)
    ctx = paper_context()
    s = ready(make_scheduler("cmu"), ctx)
    groups = rng.choice(5, size=4000, p=PAPER_P)
    feed(s, [(int(g), int(rng.integers(3))) for g in groups])
    assert np.allclose(s.c(0), PAPER_P, atol=0.02)
    assert sum(s.c(0)) == pytest.approx(1.0)


def test_runs_from_the_cli_deterministically(tmp_path):
    from mrsched.cli import main

    outs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        assert main(["run", "--scheduler", "cmu", "--tasks", "60", "--seed", "3", "--out", str(out)]) == 0
        outs.append((out / "tasks.csv").read_text())
    assert outs[0] == outs[1]
    est = json.loads((tmp_path / "run0" / "estimates.json").read_text())
    last = est[-1]
    assert sum(last["transfer_samples"]) > 0 and all(m == pytest.approx(55.0) for m in last["mean_transfer_s"])
    assert main(["run", "--scheduler", "cmu:known=2", "--tasks", "5", "--out", str(tmp_path / "bad")]) == 2
