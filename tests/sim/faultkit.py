"""Helpers for the fault tests: the paper scenario with [execution] and [faults] tables, and a stepping monitor."""

from __future__ import annotations

from mrsched.sim import SimConfig, Simulation
from mrsched.world.builtin import load_scenario
from mrsched.world.scenario import Scenario, scenario_from_dict, scenario_to_dict


def paper_with(execution: dict | None = None, faults: dict | None = None) -> Scenario:
    d = scenario_to_dict(load_scenario("paper"))
    if execution:
        d["execution"] = execution
    if faults:
        d["faults"] = faults
    return scenario_from_dict(d, source="test")


def run_watched(sim: Simulation, stall_bound: int = 60):
    """Step to the end, checking every step: no robot enters a blocked cell, a slowed robot keeps its pace, no
    transfer starts at a closed drop point, and the fleet never freezes (nothing moves, loads or transfers
    while tasks are open and no fault is active) for ``stall_bound`` steps. Returns the views seen."""
    frozen = 0
    prev = sim.view()
    last_move: dict[int, int] = {}
    while sim.step():
        v = sim.view()
        blocked = set(v.blocked_cells)
        for a, b in zip(prev.robots, v.robots, strict=True):
            if a.cell != b.cell:
                # (the view after a step shows the faults that held during it: they start and end at its start)
                assert b.cell not in blocked, f"t={v.t}: M{b.id + 1} entered a blocked cell"
                assert not b.broken, f"t={v.t}: broken M{b.id + 1} moved"
                if b.slow_every > 1 and b.id in last_move:
                    assert v.t - last_move[b.id] >= b.slow_every, f"t={v.t}: slow M{b.id + 1} moved too often"
                last_move[b.id] = v.t
        for da, db in zip(prev.drops, v.drops, strict=True):
            if db.down and db.serving is not None and (da.serving is None or da.serving.task != db.serving.task):
                raise AssertionError(f"t={v.t}: D{db.id + 1} started a transfer while down")
        busy = any(a.cell != b.cell for a, b in zip(prev.robots, v.robots, strict=True)) or any(
            d.serving is not None for d in v.drops) or any(r.state.label == "loading" for r in v.robots)
        faulted = bool(blocked) or any(r.broken or r.slow_every > 1 for r in v.robots) or any(d.down for d in v.drops)
        open_tasks = v.released > v.done
        frozen = frozen + 1 if (open_tasks and not busy and not faulted) else 0
        assert frozen < stall_bound, f"t={v.t}: no progress for {stall_bound} steps with no fault active"
        prev = v
    return sim.result()


def make(scenario: Scenario, **cfg) -> Simulation:
    return Simulation(SimConfig(scenario=scenario, **cfg))
