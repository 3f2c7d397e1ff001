"""Execution uncertainty and faults (issue 10): nothing lost, no collision, no deadlock, blocked_moves 0 for
cbs/ecbs under delays, each fault does what it says, and a seed fixes everything."""

from __future__ import annotations

import json

import pytest
from faultkit import make, paper_with, run_watched
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrsched.sim import tasks_csv
from mrsched.sim.view import RobotState


def _check_done(res):
    s = res.summary
    assert s["tasks_done"] == s["tasks"] and s["tasks_lost"] == 0 and s["collisions"] == 0
    for r in res.records:
        assert r.done and r.created_s <= r.allocated_s <= r.start_s <= r.loaded_s <= r.transfer_start_s
        assert r.transfer_start_s < r.transfer_end_s


@pytest.mark.parametrize("planner", ["cbs", "ecbs"])
def test_coordinated_plans_never_need_a_refused_move_at_delay_02(planner):
    res = make(paper_with({"delay_prob": 0.2}), planner=planner, tasks=60, seed=3).run()
    _check_done(res)
    s = res.summary
    assert s["delayed_moves"] > 500 and s["blocked_moves"] == 0
    assert s["adg_waits"] > 0  # the dependency graph did hold robots back


def test_astar_recovers_reactively_under_delays():
    res = make(paper_with({"delay_prob": 0.2}), planner="astar", tasks=60, seed=3).run()
    _check_done(res)
    assert res.summary["adg_waits"] == 0 and res.summary["delayed_moves"] > 500


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), delay=st.sampled_from([0.0, 0.05, 0.2]),
       planner=st.sampled_from(["astar", "cbs", "ecbs"]), mtbf=st.sampled_from([400, 1500]),
       handover=st.booleans(), events=st.lists(st.tuples(
           st.integers(0, 600), st.sampled_from(["robot", "drop", "slow", "cells"]), st.integers(0, 19),
           st.integers(20, 300)), max_size=4))
def test_random_faults_lose_nothing_and_never_deadlock(seed, delay, planner, mtbf, handover, events):
    evs = []
    for t, kind, i, dur in events:
        target = {"robot": f"M{i + 1}", "slow": f"M{i + 1}", "drop": f"D{i % 3 + 1}",
                  "cells": [[12, 5 + (i % 3) * 3], [13, 5 + (i % 3) * 3]]}[kind]
        evs.append({"t_s": t, "kind": kind, "target": target, "duration_s": dur})
    faults = {"robot_mtbf_s": mtbf, "robot_mttr_s": 120, "drop_mtbf_s": 2 * mtbf, "drop_mttr_s": 60,
              "carried_load": "handover" if handover else "wait", "events": evs}
    sim = make(paper_with({"delay_prob": delay, "transfer_time": "uniform(45, 65)"}, faults), planner=planner,
               tasks=20, seed=seed)
    res = run_watched(sim)
    _check_done(res)
    if planner != "astar":
        assert res.summary["blocked_moves"] == 0
    assert res.summary["robot_faults"] == sum(1 for f in res.faults if f["kind"] == "robot")


def test_a_broken_robots_queued_tasks_go_to_working_robots_of_its_group():
    # M15..M20 are group 5 (p = 0.5): break M15 once tasks have queued up behind its current one.
    base = make(paper_with(), tasks=80, seed=1)
    for _ in range(400):
        base.step()
    busy = max(base.view().robots, key=lambda r: len(r.queue))
    assert len(busy.queue) >= 1, "seed 1 should queue tasks by t=400"
    queued = list(busy.queue)
    sc = paper_with(faults={"events": [{"t_s": 400, "kind": "robot", "target": f"M{busy.id + 1}",
                                        "duration_s": 600}]})
    sim = make(sc, tasks=80, seed=1)
    res = run_watched(sim)
    _check_done(res)
    group = busy.group
    for k in queued:
        rec = res.records[k]
        assert rec.reallocations == 1 and rec.robot != busy.id
        assert sim.fleet.group[rec.robot] == group
    assert res.summary["robot_faults"] == 1 and res.summary["reallocations"] >= len(queued)
    (entry,) = res.faults
    assert entry == {"t_s": 400, "end_s": 1000, "kind": "robot", "target": f"M{busy.id + 1}",
                     "source": "scheduled"}
    assert res.summary["downtime_s"] == 600


def test_carried_load_waits_for_the_repair_or_is_handed_over():
    def run(mode):
        sc = paper_with(faults={"carried_load": mode, "events": [
            {"t_s": t, "kind": "robot", "target": f"M{r}", "duration_s": 400} for t in (150, 300) for r in (15, 16)]})
        return make(sc, tasks=60, seed=2).run()

    wait, hand = run("wait"), run("handover")
    _check_done(wait)
    _check_done(hand)
    assert wait.summary["robot_faults"] == hand.summary["robot_faults"] == 2
    assert hand.summary["reallocations"] >= wait.summary["reallocations"]
    assert tasks_csv(wait.records) != tasks_csv(hand.records)


def test_a_drop_point_down_serves_nobody_and_tells_the_scheduler():
    from mrsched.scheduling.fcfs import FCFSScheduler

    class Told(FCFSScheduler):
        def __init__(self):
            self.told = []

        def on_drop_status(self, drop, up, t):
            self.told.append((drop, up, t))

    from mrsched.sim import SimConfig, Simulation

    sched = Told()
    sc = paper_with(faults={"events": [{"t_s": 300, "kind": "drop", "target": "D2", "duration_s": 500}]})
    sim = Simulation(SimConfig(scenario=sc, tasks=60, seed=4), scheduler=sched)
    res = run_watched(sim)
    _check_done(res)
    assert sched.told == [(1, False, 300.0), (1, True, 800.0)]
    for r in res.records:
        if r.drop == 1:
            assert not (300 <= r.transfer_start_s < 800), r
    assert any(r.fault_wait_s > 0 for r in res.records if r.drop == 1)
    assert res.summary["drop_faults"] == 1 and res.summary["mean_fault_wait_s"] > 0


def test_blocked_cells_are_routed_around_and_a_robot_inside_waits():
    # The aisle column x=12 between rows 5 and 11 (robots cross it between the shelves).
    cells = [[12, y] for y in range(5, 12)] + [[11, y] for y in range(5, 12)]
    sc = paper_with(faults={"events": [{"t_s": 100, "kind": "cells", "target": cells, "duration_s": 900}]})
    res = run_watched(make(sc, planner="cbs", tasks=40, seed=0))
    _check_done(res)
    assert res.summary["cell_faults"] == 1 and res.summary["blocked_moves"] == 0
    assert res.faults[0]["cells"][0] == [12, 5]


def test_same_seed_same_faults_same_tasks_csv():
    def once():
        sc = paper_with({"delay_prob": 0.1, "load_time": "lognormal(5, 2)", "planning_latency_s_per_kexp": 0.2},
                        {"robot_mtbf_s": 900, "robot_mttr_s": 200, "drop_mtbf_s": 1800, "drop_mttr_s": 100})
        return make(sc, planner="ecbs", tasks=40, seed=7).run()

    a, b = once(), once()
    assert tasks_csv(a.records) == tasks_csv(b.records)
    assert json.dumps(a.faults) == json.dumps(b.faults) and a.faults


def test_the_task_stream_is_the_same_with_faults_and_delays():
    plain = make(paper_with(), tasks=50, seed=5)
    faulty = make(paper_with({"delay_prob": 0.2}, {"robot_mtbf_s": 300, "robot_mttr_s": 100}), tasks=50, seed=5)
    assert plain.tasks == faulty.tasks


def test_planning_latency_holds_the_replanned_robots():
    fast = make(paper_with(), planner="cbs", tasks=30, seed=0).run()
    slow = make(paper_with({"planning_latency_s_per_kexp": 10.0}), planner="cbs", tasks=30, seed=0).run()
    _check_done(slow)
    assert slow.summary["completion_s"] > fast.summary["completion_s"]


def test_transfer_times_follow_their_distribution():
    res = make(paper_with({"transfer_time": "uniform(40, 70)"}), tasks=80, seed=0).run()
    spans = [r.transfer_end_s - r.transfer_start_s for r in res.records]
    assert min(spans) >= 40 and max(spans) <= 70 and len(set(spans)) > 10


def test_a_run_stopped_by_its_time_limit_lists_each_unfinished_task_with_a_reason():
    from mrsched.sim import SimConfig, Simulation, SimulationError

    sc = paper_with(faults={"events": [{"t_s": 0, "kind": "drop", "target": f"D{j}", "duration_s": 10_000}
                                       for j in (1, 2, 3)]})
    sim = Simulation(SimConfig(scenario=sc, tasks=6, seed=0, max_time_s=400))
    with pytest.raises(SimulationError, match=r"6 tasks not done after 400 s: task 0 .*D\d down") as e:
        sim.run()
    assert all(f"task {k} " in str(e.value) for k in range(6))
    assert {u["task"] for u in sim.unfinished()} == set(range(6))
    assert sim.view().robots[0].state in tuple(RobotState)
