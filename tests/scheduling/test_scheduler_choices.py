"""Each scheduler's choice on hand-built queues, ties included (docs/design.md §5; paper Algorithm 1)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers_sched import PAPER_P, paper_context, waiting

from mrsched.bandits import DemandEstimator
from mrsched.scheduling import (
    DartsScheduler,
    FCFSScheduler,
    MinInterferenceScheduler,
    OracleScheduler,
    RateMonotonicScheduler,
    darts_order,
    make_scheduler,
)
from mrsched.scheduling.base import WaitingRobot
from mrsched.types import Task


def ready(s, ctx, seed=0):
    s.reset(ctx, np.random.default_rng(seed))
    return s


# -- FCFS ------------------------------------------------------------------------------------------------
def test_fcfs_serves_the_earliest_arrival():
    ctx = paper_context()
    s = ready(FCFSScheduler(), ctx)
    assert s.choose(0, waiting(ctx, (16, 12.0), (0, 30.0), (9, 7.5)), 40.0).robot == 9


def test_fcfs_tie_goes_to_lower_id():
    ctx = paper_context()
    s = ready(FCFSScheduler(), ctx)
    assert s.choose(0, waiting(ctx, (16, 7.0), (9, 7.0), (12, 8.0)), 40.0).robot == 9


# -- rate-monotonic --------------------------------------------------------------------------------------
def test_rm_serves_the_shortest_period_even_if_it_arrived_last():
    cycle = [100.0] * 20
    cycle[5], cycle[17] = 60.0, 80.0
    ctx = paper_context(cycle=cycle)
    s = ready(RateMonotonicScheduler(), ctx)
    assert s.choose(0, waiting(ctx, (17, 1.0), (0, 2.0), (5, 50.0)), 60.0).robot == 5
    assert s.choose(0, waiting(ctx, (17, 1.0), (0, 2.0)), 60.0).robot == 17


def test_rm_equal_periods_go_fcfs_then_lower_id():
    cycle = [100.0] * 20
    cycle[3] = cycle[10] = cycle[14] = 70.0
    ctx = paper_context(cycle=cycle)
    s = ready(RateMonotonicScheduler(), ctx)
    assert s.choose(0, waiting(ctx, (14, 5.0), (10, 3.0), (0, 1.0)), 9.0).robot == 10
    assert s.choose(0, waiting(ctx, (14, 3.0), (10, 3.0), (3, 3.0)), 9.0).robot == 3


def test_rm_ignores_demand_feedback():
    cycle = [100.0] * 20
    cycle[0] = 50.0
    ctx = paper_context(cycle=cycle)
    s = ready(RateMonotonicScheduler(), ctx)
    for i in range(100):
        s.on_task_allocated(Task(i, i, 4, 0), 4, float(i))  # all demand on Ψ5
    assert s.choose(0, waiting(ctx, (16, 0.0), (0, 10.0)), 11.0).robot == 0


# -- min-interference ------------------------------------------------------------------------------------
def test_mi_serves_the_largest_own_backlog():
    backlog = [0] * 20
    backlog[0], backlog[16], backlog[9] = 1, 3, 2
    ctx = paper_context(backlog=backlog)
    s = ready(MinInterferenceScheduler(), ctx)
    assert s.choose(0, waiting(ctx, (0, 0.0), (9, 1.0), (16, 5.0)), 6.0).robot == 16


def test_mi_own_backlog_outranks_group_backlog():
    backlog = [0] * 20
    backlog[16] = 3  # Ψ5 total 3
    backlog[0], backlog[1], backlog[2] = 2, 4, 4  # Ψ1 total 10, but robot 0's own is only 2
    ctx = paper_context(backlog=backlog)
    s = ready(MinInterferenceScheduler(), ctx)
    assert s.choose(0, waiting(ctx, (0, 0.0), (16, 9.0)), 10.0).robot == 16


def test_mi_equal_own_backlog_goes_to_the_busier_group():
    backlog = [0] * 20
    backlog[0] = backlog[16] = 2  # robot 0 in Ψ1, robot 16 in Ψ5
    backlog[1] = backlog[2] = 2  # Ψ1 total 6, Ψ5 total 2
    ctx = paper_context(backlog=backlog)
    s = ready(MinInterferenceScheduler(), ctx)
    assert s.group_backlog() == [6, 0, 0, 0, 2]
    assert s.choose(0, waiting(ctx, (16, 0.0), (0, 9.0)), 10.0).robot == 0


def test_mi_full_tie_goes_fcfs_then_lower_id():
    backlog = [1] * 20
    ctx = paper_context(backlog=backlog)
    s = ready(MinInterferenceScheduler(), ctx)
    # robots 0 and 4 belong to groups of equal size (4) and equal total backlog
    assert s.choose(0, waiting(ctx, (4, 2.0), (0, 3.0)), 5.0).robot == 4
    assert s.choose(0, waiting(ctx, (4, 2.0), (0, 2.0)), 5.0).robot == 0


def test_mi_reads_the_live_backlog():
    ctx = paper_context()
    s = ready(MinInterferenceScheduler(), ctx)
    q = waiting(ctx, (0, 0.0), (16, 1.0))
    assert s.choose(0, q, 2.0).robot == 0
    ctx.backlog[16] = 4  # the simulator updates the list in place
    assert s.choose(0, q, 2.0).robot == 16


# -- DARTS (Algorithm 1) ---------------------------------------------------------------------------------
class FixedDemand(DemandEstimator):
    """A stand-in estimator with a fixed κ, to test Algorithm 1 alone."""

    def __init__(self, est):
        self.est = np.array(est, dtype=float)

    def reset(self, n_groups, rng):
        pass

    def observe(self, group):
        pass

    def estimates(self):
        return self.est


def test_algorithm1_order_is_group_by_group_in_kappa_order_fcfs_inside():
    ctx = paper_context()
    q = waiting(ctx, (0, 5.0), (16, 9.0), (9, 1.0), (1, 2.0), (17, 3.0), (12, 0.5))
    # κ = Ψ5, Ψ1, Ψ3, Ψ4, Ψ2
    lam = darts_order(q, [4, 0, 2, 3, 1])
    assert [w.robot for w in lam] == [17, 16, 1, 0, 9, 12]
    assert [w.group for w in lam] == [4, 4, 0, 0, 2, 3]


def test_algorithm1_groups_missing_from_kappa_come_last_fcfs():
    ctx = paper_context()
    q = waiting(ctx, (0, 5.0), (16, 9.0), (9, 1.0))
    assert [w.robot for w in darts_order(q, [0])] == [0, 9, 16]


def test_darts_serves_by_the_estimators_kappa():
    ctx = paper_context()
    s = ready(DartsScheduler(estimator=FixedDemand([0.3, 0.1, 0.05, 0.05, 0.5])), ctx)
    q = waiting(ctx, (0, 1.0), (9, 0.0), (16, 8.0), (17, 7.0))
    assert s.kappa(0) == [4, 0, 1, 2, 3]
    assert s.choose(0, q, 9.0).robot == 17  # Ψ5 first, FCFS inside Ψ5
    served = []
    rest = list(q)
    while rest:
        w = s.choose(0, rest, 9.0)
        served.append(w.robot)
        rest.remove(w)
    assert served == [17, 16, 0, 9]


def test_darts_equal_estimates_tie_to_lower_group_then_fcfs():
    ctx = paper_context()
    s = ready(DartsScheduler(estimator=FixedDemand([0.2, 0.2, 0.2, 0.2, 0.2])), ctx)
    assert s.kappa(0) == [0, 1, 2, 3, 4]
    assert s.choose(0, waiting(ctx, (16, 0.0), (5, 1.0), (2, 3.0)), 4.0).robot == 2
    assert s.choose(0, waiting(ctx, (2, 3.0), (1, 3.0)), 4.0).robot == 1


def test_darts_bandit_learns_to_put_the_busiest_group_first():
    ctx = paper_context()
    s = ready(make_scheduler("darts"), ctx, seed=11)
    env = np.random.default_rng(12)
    for i in range(3000):
        g = int(env.choice(5, p=PAPER_P))
        s.on_task_allocated(Task(i, float(i), g, 0), g, float(i))
    snap = s.snapshot()
    assert snap["kappa"][:2] == [4, 0]
    assert np.allclose(snap["estimates"], PAPER_P, atol=0.05)
    assert s.choose(0, waiting(ctx, (0, 0.0), (16, 5.0)), 6.0).robot == 16
    assert len(s.history) == 3000 and s.history[-1]["estimates"] == snap["estimates"]


def test_darts_default_agents_is_one_per_fixed_base_robot():
    ctx = paper_context()
    s = ready(DartsScheduler(), ctx)
    s.on_task_allocated(Task(0, 0.0, 1, 0), 1, 0.0)
    assert s.estimator.n_agents == ctx.n_drops == 3
    assert len(s.snapshot()["last_choices"]) == 3
    s = ready(DartsScheduler(agents=5), ctx)
    assert s.estimator.n_agents == 5


def test_darts_unshared_drop_point_j_uses_agent_js_kappa():
    ctx = paper_context()
    s = ready(DartsScheduler(shared=False), ctx, seed=3)
    env = np.random.default_rng(4)
    for i in range(40):
        g = int(env.choice(5, p=PAPER_P))
        s.on_task_allocated(Task(i, float(i), g, 0), g, float(i))
    kappas = [s.kappa(j) for j in range(3)]
    assert kappas == [s.estimator.priority(agent=j) for j in range(3)]
    assert s.snapshot()["kappa_by_drop"] == kappas
    assert len({tuple(k) for k in kappas}) > 1  # 40 tasks: the agents' own posteriors disagree
    q = [
        WaitingRobot(robot=r, group=g, arrival_s=float(g), task=r)
        for g, r in zip(range(5), (0, 4, 8, 11, 14), strict=True)
    ]
    for j in range(3):
        assert s.choose(j, q, 9.0).group == kappas[j][0]


def test_oracle_orders_by_the_true_probabilities():
    ctx = paper_context()
    s = ready(OracleScheduler([0.1, 0.6, 0.05, 0.05, 0.2]), ctx)
    assert s.snapshot()["kappa"] == [1, 4, 0, 2, 3]
    s.on_task_allocated(Task(0, 0.0, 0, 0), 0, 0.0)  # learns nothing
    assert s.snapshot()["kappa"] == [1, 4, 0, 2, 3]
    assert s.choose(0, waiting(ctx, (0, 0.0), (16, 1.0), (5, 2.0)), 3.0).robot == 5


def test_darts_full_counts_allocations():
    ctx = paper_context()
    s = ready(make_scheduler("darts-full"), ctx)
    for i, g in enumerate([2, 2, 2, 0, 4]):
        s.on_task_allocated(Task(i, float(i), g, 0), g, float(i))
    snap = s.snapshot()
    assert snap["kappa"][0] == 2
    assert snap["counts"] == [1.0, 0.0, 3.0, 0.0, 1.0]
    assert snap["estimates"][2] == pytest.approx(4 / 7)
