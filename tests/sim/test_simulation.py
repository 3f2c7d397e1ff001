"""The simulator: invariants across seeds, timestamps, auction groups, determinism, invariant checker."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrsched.planning.lifelong import LifelongPlanner, PlanRequest, PlanResult
from mrsched.sim import SimConfig, Simulation, SimulationError, run, tasks_csv


def _check_records(res, service_s=55):
    assert res.summary["tasks_done"] == res.summary["tasks"]
    for r in res.records:
        assert r.done
        seq = [r.created_s, r.allocated_s, r.start_s, r.pickup_arrival_s, r.loaded_s, r.drop_arrival_s,
               r.transfer_start_s, r.transfer_end_s]
        assert all(a <= b for a, b in zip(seq, seq[1:], strict=False)), seq
        assert r.transfer_end_s - r.transfer_start_s == service_s
        assert r.waiting_s >= 0
        assert r.allocated_s - r.created_s < 1.0  # auctioned at the first step after creation


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_paper_run_completes_with_invariants(seed):
    res = run(SimConfig(tasks=200, seed=seed))
    _check_records(res)
    s = res.summary
    # From the raw timestamps and the scenario's own p (not the record's properties the summary uses).
    from mrsched.world.builtin import PAPER_P

    wait = [r.transfer_start_s - r.drop_arrival_s for r in res.records]
    assert s["waiting_s"] == pytest.approx(sum(wait), abs=0.01)
    dapi = sum(w * PAPER_P[r.pickup] for w, r in zip(wait, res.records, strict=True))
    assert s["dapi"] == pytest.approx(dapi, abs=0.01)
    assert s["completion_s"] == pytest.approx(sum(r.transfer_end_s - r.created_s for r in res.records), abs=0.01)


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), tasks=st.integers(1, 40),
       scheduler=st.sampled_from(["fcfs", "rm", "mi", "darts", "oracle"]))
def test_invariants_hold_for_random_runs(seed, tasks, scheduler):
    res = run(SimConfig(tasks=tasks, seed=seed, scheduler=scheduler))
    _check_records(res)


def test_auction_gives_every_task_to_a_robot_of_its_group():
    sim = Simulation(SimConfig(tasks=120, seed=7))
    res = sim.run()
    group_of = {rv.id: rv.group for rv in sim.view().robots}
    assert {group_of[rec.robot] for rec in res.records if rec.pickup == 4} == {4}
    for rec in res.records:
        assert group_of[rec.robot] == rec.pickup, rec


def test_same_seed_same_tasks_for_every_planner_and_scheduler():
    base = Simulation(SimConfig(tasks=50, seed=3)).tasks
    for sched in ("fcfs", "darts", "rm"):
        assert Simulation(SimConfig(tasks=50, seed=3, scheduler=sched)).tasks == base
    assert Simulation(SimConfig(tasks=50, seed=4)).tasks != base


def test_rerun_is_byte_identical():
    a = tasks_csv(run(SimConfig(tasks=60, seed=11, scheduler="darts")).records)
    b = tasks_csv(run(SimConfig(tasks=60, seed=11, scheduler="darts")).records)
    assert a == b


class _Jumper(LifelongPlanner):
    """A broken planner whose paths skip cells: the simulator must refuse to execute them."""

    name = "jumper"
    coordinated = False

    def plan(self, req: PlanRequest) -> PlanResult:
        g = req.grid
        out = {}
        for r in req.changed:
            far = next(c for c in range(g.size) if g.free[c] and g.distance(c, req.starts[r]) == 2)
            out[r] = [req.starts[r], far]
        return PlanResult(out)


def test_simulator_raises_on_a_jump():
    sim = Simulation(SimConfig(tasks=3, seed=0), planner=_Jumper())
    with pytest.raises(SimulationError, match="jump"):
        for _ in range(500):
            sim.step()


def test_oracle_learns_the_shifted_demand_at_the_shift():
    res = run(SimConfig(scenario="paper-shift", scheduler="oracle", tasks=120, seed=1))
    before = [e for e in res.estimates if e["task"] < 100]
    after = [e for e in res.estimates if e["task"] >= 100]
    from mrsched.world.builtin import PAPER_P, SHIFT_P

    assert before and after
    assert all(e["estimates"] == list(PAPER_P) for e in before)
    assert all(e["estimates"] == list(SHIFT_P) for e in after)
    assert {r.p_pickup for r in res.records if r.id >= 100} <= set(SHIFT_P)


def test_cbs_run_is_decided_by_its_budget_not_the_clock():
    """Seed 5 with min-interference has a CBS call of ~250k expansions (>1 s here): the deterministic search budget,
    not the wall-clock limit, decides it, so a run with a far longer clock limit is byte-identical."""
    cfg = dict(planner="cbs", scheduler="mi", tasks=200, seed=5)
    a = run(SimConfig(**cfg))
    b = run(SimConfig(**cfg, planner_options={"time_limit_s": 120.0}))
    assert tasks_csv(a.records) == tasks_csv(b.records)
    assert a.summary["fallbacks"] == b.summary["fallbacks"] == 0


@pytest.mark.parametrize("scheduler", ["fcfs", "darts"])
def test_full_bays_are_granted_first_come_first_served(scheduler):
    """A robot that loaded earlier never gets a bay cell of its drop point later than one that loaded after it."""
    res = run(SimConfig(tasks=200, seed=9, scheduler=scheduler))
    held = [r for r in res.records if r.bay_granted_s > r.loaded_s]
    assert held, "seed 9 should fill a bay at least once"
    for a in held:
        for b in held:
            if a.drop == b.drop and a.loaded_s < b.loaded_s and b.bay_granted_s > b.loaded_s:
                assert a.bay_granted_s <= b.bay_granted_s, (a, b)
    s = res.summary
    assert s["held_s"] == pytest.approx(sum(r.bay_granted_s - r.loaded_s for r in res.records), abs=0.01)
    assert s["dapi_with_hold"] >= s["dapi"]


def test_oracle_under_the_override_wrapper_learns_the_shift_too():
    from mrsched.scheduling import make_scheduler
    from mrsched.scheduling.override import OverrideScheduler
    from mrsched.world.builtin import load_scenario

    cfg = SimConfig(scenario="paper-shift", scheduler="oracle", tasks=130, seed=0)
    plain = run(cfg)
    oracle = make_scheduler("oracle", true_p=load_scenario("paper-shift").p)
    wrapped = Simulation(cfg, scheduler=OverrideScheduler(oracle))
    assert tasks_csv(wrapped.run().records) == tasks_csv(plain.records)
