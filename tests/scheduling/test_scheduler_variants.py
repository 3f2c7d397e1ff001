"""The paper's other readings, by option, on hand-built queues (docs/design.md §5, "Our reading")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers_sched import paper_context, waiting

from mrsched.errors import InputError
from mrsched.scheduling import DartsScheduler, RateMonotonicScheduler, make_scheduler
from mrsched.scheduling.base import WaitingRobot
from mrsched.scheduling.darts import lookahead_order
from mrsched.types import Task


def ready(s, ctx, seed=0):
    s.reset(ctx, np.random.default_rng(seed))
    return s


def feed(s, allocations):
    """Tell ``s`` of allocations ``(group, drop)`` one second apart."""
    for i, (g, j) in enumerate(allocations):
        s.on_task_allocated(Task(i, float(i), g, j), g, float(i))


# -- darts:scope ----------------------------------------------------------------------------------------
def test_scope_drop_learns_each_drop_points_own_demand():
    ctx = paper_context()
    s = ready(make_scheduler("darts", scope="drop", epsilon="0"), ctx, seed=1)
    # D1 sees only Ψ5, D2 only Ψ3; D3 sees nothing
    feed(s, [(4, 0), (2, 1)] * 200)
    assert s.kappa(0)[0] == 4
    assert s.kappa(1)[0] == 2
    snap = s.snapshot()
    assert snap["kappa_by_drop"][:2] == [s.kappa(0), s.kappa(1)]
    assert len(snap["estimates_by_drop"]) == 3
    assert snap["estimates_by_drop"][2] == [0.5] * 5  # D3's agent is still at the prior
    q = waiting(ctx, (0, 0.0), (8, 1.0), (16, 2.0))  # Ψ1, Ψ3, Ψ5 in the bay
    assert s.choose(0, q, 3.0).robot == 16
    assert s.choose(1, q, 3.0).robot == 8


def test_scope_global_shares_one_kappa_across_drop_points():
    ctx = paper_context()
    s = ready(make_scheduler("darts", epsilon="0"), ctx, seed=1)
    feed(s, [(4, 0), (4, 0), (2, 1)] * 200)
    assert s.kappa(0) == s.kappa(1) == s.kappa(2)
    assert s.kappa(1)[0] == 4  # D2 follows the warehouse's demand, not its own


def test_scope_drop_refuses_agents_and_shared_and_bad_values():
    with pytest.raises(InputError, match="scope"):
        make_scheduler("darts", scope="everywhere")
    with pytest.raises(InputError, match="scope=drop"):
        make_scheduler("darts", scope="drop", agents="2")
    with pytest.raises(InputError, match="takes no option"):
        make_scheduler("rm", scope="drop")


def test_darts_full_scope_drop_counts_per_drop_point():
    ctx = paper_context()
    s = ready(make_scheduler("darts-full", scope="drop"), ctx)
    feed(s, [(1, 0), (1, 0), (3, 2)])
    assert s.kappa(0)[0] == 1 and s.kappa(2)[0] == 3 and s.kappa(1) == [0, 1, 2, 3, 4]


# -- rm:period -------------------------------------------------------------------------------------------
def test_rm_observed_period_ranks_the_most_frequent_group_at_that_drop_point():
    cycle = [100.0] * 20
    cycle[0] = 10.0  # by nominal cycle, robot 0 (Ψ1) goes first everywhere
    ctx = paper_context(cycle=cycle)
    s = ready(RateMonotonicScheduler(period="observed"), ctx)
    # at D1: Ψ5 released every 2 s, Ψ1 every 10 s; at D2 only Ψ1 (every 10 s)
    for k in range(11):
        t = 2.0 * k
        s.on_task_allocated(Task(k, t, 4, 0), 4, t)
    for k in range(3):
        t = 10.0 * k
        s.on_task_allocated(Task(100 + k, t, 0, 0), 0, t)
        s.on_task_allocated(Task(200 + k, t, 0, 1), 0, t)
    assert s.observed_period(0, 4) == pytest.approx(2.0)
    assert s.observed_period(0, 0) == pytest.approx(10.0)
    assert math.isinf(s.observed_period(1, 4))
    q = waiting(ctx, (0, 0.0), (16, 5.0))
    assert s.choose(0, q, 30.0).robot == 16  # shorter observed period at D1
    assert s.choose(1, q, 30.0).robot == 0  # Ψ5 never released at D2: no period, ranks last
    assert RateMonotonicScheduler().reset(ctx, np.random.default_rng(0)) is None
    cyc = ready(RateMonotonicScheduler(), ctx)
    assert cyc.choose(0, q, 30.0).robot == 0  # today's reading ignores the releases


def test_rm_observed_without_periods_is_fcfs_and_snapshot_says_none():
    ctx = paper_context()
    s = ready(make_scheduler("rm", period="observed"), ctx)
    s.on_task_allocated(Task(0, 0.0, 4, 0), 4, 0.0)  # one release: no period yet
    assert s.choose(0, waiting(ctx, (16, 3.0), (0, 1.0)), 4.0).robot == 0
    assert s.snapshot()["period_by_drop"][0] == [None] * 5
    assert make_scheduler("rm").snapshot() == {}
    with pytest.raises(InputError, match="period"):
        make_scheduler("rm", period="nominal")


# -- darts:lookahead --------------------------------------------------------------------------------------
class Incoming:
    """A stand-in for the simulator's list of robots on their way to each drop point."""

    def __init__(self):
        self.by_drop = {0: [], 1: [], 2: []}

    def __call__(self, drop):
        return list(self.by_drop[drop])


def looked(lookahead, incoming):
    ctx = paper_context()
    ctx.incoming = incoming
    s = ready(make_scheduler("darts", lookahead=str(lookahead), epsilon="0"), ctx, seed=2)
    feed(s, [(4, 0), (4, 0), (0, 0)] * 40)  # κ: Ψ5, Ψ1, ...
    assert s.kappa(0)[:2] == [4, 0]
    return ctx, s


def test_lookahead_idles_for_a_higher_priority_robot_within_s():
    inc = Incoming()
    ctx, s = looked(20, inc)
    inc.by_drop[0] = [WaitingRobot(robot=17, group=4, arrival_s=110.0, task=7)]
    q = waiting(ctx, (0, 50.0))  # only a Ψ1 robot in the bay
    assert s.choose(0, q, 95.0) is None  # Ψ5 expected in 15 s ≤ 20 s: idle
    inc.by_drop[0] = []  # it arrived: Algorithm 1 serves it before the Ψ1 robot that came first
    assert s.choose(0, waiting(ctx, (0, 50.0), (17, 110.0)), 110.0).robot == 17


def test_lookahead_serves_when_the_robot_is_too_far_or_not_higher():
    inc = Incoming()
    ctx, s = looked(20, inc)
    q = waiting(ctx, (0, 50.0))
    inc.by_drop[0] = [WaitingRobot(robot=17, group=4, arrival_s=130.0, task=7)]
    assert s.choose(0, q, 100.0).robot == 0  # 30 s away > 20 s
    inc.by_drop[0] = [WaitingRobot(robot=1, group=0, arrival_s=101.0, task=8)]
    assert s.choose(0, q, 100.0).robot == 0  # same group: the robot in the bay came first
    inc.by_drop[0] = [WaitingRobot(robot=8, group=2, arrival_s=101.0, task=9)]
    assert s.choose(0, q, 100.0).robot == 0  # lower priority group
    inc.by_drop[1] = [WaitingRobot(robot=17, group=4, arrival_s=101.0, task=7)]
    assert s.choose(0, q, 100.0).robot == 0  # on its way to another drop point


def test_lookahead_waits_for_one_robot_at_most_s_seconds():
    inc = Incoming()
    ctx, s = looked(10, inc)
    q = waiting(ctx, (0, 50.0))
    inc.by_drop[0] = [WaitingRobot(robot=17, group=4, arrival_s=105.0, task=7)]
    assert s.choose(0, q, 100.0) is None
    inc.by_drop[0] = [WaitingRobot(robot=17, group=4, arrival_s=109.0, task=7)]  # it got delayed
    assert s.choose(0, q, 105.0) is None
    assert s.choose(0, q, 110.0).robot == 0  # waited 10 s for it: serve the bay


def test_lookahead_zero_and_no_simulator_hook_order_the_bay_only():
    inc = Incoming()
    inc.by_drop[0] = [WaitingRobot(robot=17, group=4, arrival_s=101.0, task=7)]
    ctx, s = looked(0, inc)
    assert s.choose(0, waiting(ctx, (0, 50.0)), 100.0).robot == 0
    ctx2, s2 = looked(30, None)
    assert s2.choose(0, waiting(ctx2, (0, 50.0)), 100.0).robot == 0
    with pytest.raises(InputError, match="lookahead"):
        make_scheduler("darts", lookahead="-1")


def test_lookahead_order_puts_bay_robots_first_within_a_group():
    ctx = paper_context()
    bay = waiting(ctx, (1, 40.0), (16, 60.0))
    coming = [WaitingRobot(robot=0, group=0, arrival_s=30.0, task=5),
              WaitingRobot(robot=18, group=4, arrival_s=70.0, task=6)]
    lam = lookahead_order(bay, coming, [4, 0, 1, 2, 3])
    assert [w.robot for w in lam] == [16, 18, 1, 0]


def test_darts_scope_and_lookahead_defaults_are_todays():
    s = DartsScheduler()
    assert s.scope == "global" and s.lookahead == 0.0


def test_lookahead_in_a_run_idles_sometimes_and_finishes_every_task():
    from mrsched.sim import SimConfig, run

    base = run(SimConfig(scheduler="darts", tasks=80, seed=2))
    look = run(SimConfig(scheduler="darts", scheduler_options={"lookahead": "30"}, tasks=80, seed=2))
    assert look.summary["tasks_done"] == 80
    idle = [r for r in look.records if r.transfer_start_s > r.drop_arrival_s]
    assert idle  # robots waited …
    starts = {(r.drop, r.transfer_start_s) for r in base.records}
    assert {(r.drop, r.transfer_start_s) for r in look.records} != starts  # … and the service order changed
