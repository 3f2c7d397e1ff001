"""The simulation kernel's seams: an executor added from outside, observers, and the operator's commands."""

from __future__ import annotations

from collections.abc import Iterable

import pytest

from mrsched.errors import InputError
from mrsched.sim import SimConfig, Simulation, tasks_csv
from mrsched.sim.errors import SimulationError
from mrsched.sim.executor import EXECUTORS, ExecutorContext, register_executor
from mrsched.sim.observe import Observer


class StopAndGo:
    """A second executor: a robot moves only into a cell that is empty now and nobody else enters this step
    (no followers, no rotations); faults and delays are ignored but its own invariant is checked."""

    name = "stop-and-go"

    def __init__(self, ctx: ExecutorContext) -> None:
        self.ctx = ctx
        self.steps = 0

    def planned(self, robots: Iterable[int], t: int, coordinated: bool) -> None:
        pass

    def behind(self, t: int) -> bool:
        return False

    def moving_into(self, robots: Iterable[int]) -> dict[int, int]:
        return {}

    def execute(self, t: int) -> None:
        fl = self.ctx.fleet
        self.steps += 1
        claimed: set[int] = set()
        for r in range(fl.n):
            p, i = fl.path[r], fl.pidx[r]
            if i + 1 >= len(p):
                continue
            c = p[i + 1]
            if c == fl.pos[r]:
                fl.pidx[r] = i + 1
            elif fl.occ[c] < 0 and c not in claimed and not self.ctx.gate.active:
                claimed.add(c)
                fl.occ[fl.pos[r]], fl.occ[c], fl.pos[r] = -1, r, c
                fl.pidx[r] = i + 1
                self.ctx.count.moves += 1
            else:
                fl.blocked[r] += 1
                if fl.blocked[r] >= 3:
                    fl.blocked[r] = 0
                    fl.stuck.add(r)
        if len(set(fl.pos)) != len(fl.pos):
            raise SimulationError(f"t={t}: two robots share a cell")


@pytest.fixture
def stop_and_go():
    register_executor("stop-and-go", StopAndGo)
    yield
    del EXECUTORS["stop-and-go"]


def test_a_second_executor_registered_from_outside_runs_the_kernel(stop_and_go):
    sim = Simulation(SimConfig(tasks=4, seed=1, executor="stop-and-go"))
    assert isinstance(sim.executor, StopAndGo)
    res = sim.run()
    assert res.summary["tasks_done"] == 4 and res.summary["collisions"] == 0
    assert sim.executor.steps == sim.t > 0 and sim.counters().moves > 0
    # where nobody is in anybody's way it moves robots as the grid executor does
    assert tasks_csv(res.records) == tasks_csv(Simulation(SimConfig(tasks=4, seed=1)).run().records)


def test_an_unknown_executor_is_one_line_naming_the_known_ones():
    with pytest.raises(InputError, match=r"executor: unknown executor 'warp'; known: .*grid") as e:
        Simulation(SimConfig(tasks=2, executor="warp"))
    assert "\n" not in str(e.value)


class Watch(Observer):
    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def attached(self, sim):
        self.calls.append(("attached", sim.t))

    def before_step(self, sim):
        self.calls.append(("before", sim.t))

    def after_step(self, sim, more):
        self.calls.append(("after", sim.t, more))

    def on_event(self, sim, event):
        self.calls.append(("event", event["what"]))


def test_observers_see_every_step_and_every_command_and_change_nothing():
    cfg = SimConfig(tasks=6, seed=3)
    plain = Simulation(cfg).run()
    sim = Simulation(cfg)
    w = sim.add_observer(Watch())
    assert sim.advance(5) == 5 and sim.t == 5
    sim.close_drop(1, who="test")
    sim.advance(5)
    sim.open_drop(1, who="test")
    seen = []
    res = sim.run(lambda done, total: seen.append((done, total)))
    assert w.calls[0] == ("attached", 0)
    steps = [c for c in w.calls if c[0] == "after"]
    assert [c[1] for c in steps if c[2]] == list(range(1, sim.t + 1)) and steps[-1][2] is False
    assert len([c for c in w.calls if c[0] == "before"]) == len(steps)
    assert ("event", "close_drop") in w.calls and ("event", "fault_start") in w.calls
    assert seen[-1] == (6, 6) and [d for d, _ in seen] == sorted(d for d, _ in seen)
    sim.remove_observer(w)
    assert plain.summary["tasks_done"] == res.summary["tasks_done"] == 6


def test_a_command_that_changes_nothing_says_so_and_is_not_logged():
    sim = Simulation(SimConfig(tasks=3, seed=0))
    assert sim.close_drop(0)["changed"] is True
    again = sim.close_drop(0)
    assert again["changed"] is False and [e["what"] for e in sim.operator.log] == ["close_drop"]
    assert sim.open_drop(0)["changed"] and not sim.open_drop(0)["changed"]
    assert not sim.repair_robot(2)["changed"]
    assert [e["what"] for e in sim.operator.log] == ["close_drop", "open_drop"]


def test_unblocking_part_of_a_region_ends_only_the_freed_cells_record():
    sim = Simulation(SimConfig(tasks=3, seed=0))
    sim.advance(3)
    cells = [(12, 8), (12, 9), (12, 10), (12, 11)]
    sim.block_cells(cells)
    sim.advance(2)
    sim.unblock_cells(cells[:2])
    log = sim.fault_log()
    assert log is not None and len(log) == 2
    freed, still = log
    assert freed["cells"] == [list(c) for c in cells[:2]] and freed["end_s"] == 5 and freed["t_s"] == 3
    assert still["cells"] == [list(c) for c in cells[2:]] and still["end_s"] is None and still["t_s"] == 3
    assert sorted(sim.view().blocked_cells) == sorted(y * sim.grid.width + x for x, y in cells[2:])
    sim.unblock_cells(cells[2:])
    assert sim.fault_log()[1]["end_s"] == 5 and not sim.view().blocked_cells


@pytest.mark.parametrize("call, words", [
    (lambda s: s.break_robot(99), "robot must be an index in [0, 20), got 99"),
    (lambda s: s.close_drop(-1), "drop point must be an index"),
    (lambda s: s.block_cells([(0, 999)]), "off the"),
    (lambda s: s.block_cells("a"), "cells must be a list"),
    (lambda s: s.move_task(0, 1), "not waiting in a robot's queue"),
    (lambda s: s.assign(0, 1), "allocation override"),
    (lambda s: s.pin(0, 1), "override wrapper"),
])
def test_bad_operator_commands_are_one_line(call, words):
    sim = Simulation(SimConfig(tasks=3, seed=0))
    with pytest.raises(InputError) as e:
        call(sim)
    assert words in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("cfg, field", [(SimConfig(tasks=0), "tasks"), (SimConfig(seed=-1), "seed")])
def test_a_bad_config_names_its_field_not_a_flag(cfg, field):
    with pytest.raises(InputError) as e:
        Simulation(cfg)
    assert e.value.where == field and str(e.value).startswith(f"{field}: ") and "--" not in str(e.value)
