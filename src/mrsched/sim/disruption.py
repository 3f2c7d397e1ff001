"""What faults do to a run (docs/design.md §2; issue 10): the faults phase and the fault effects.

:class:`Disruptions` owns the fault book and what is down now; it changes the kernel's fleet, drop points and
plan triggers through their public fields, and gives tasks back to the allocation phase.

* A **mobile robot breaks down**: it stays in its cell as an obstacle until repaired. Its queued tasks go back
  to the auction among the working robots of its group, and so does a task it is driving to pick up. A load it
  carries waits for the repair (``carried_load = "wait"``, the default) or, with ``"handover"``, is given back
  to its pickup point and re-auctioned: the robot that wins it loads it at its own loading cell. A robot in a
  bay or being served is served as usual. Either way nothing is lost: every task stays with exactly one robot.
* A **fixed-base robot goes down**: its drop point serves nobody; a transfer in progress pauses. Robots keep
  waiting in the bay or hold before entering it. The scheduler is told (``Scheduler.on_drop_status``).
* **Blocked cells** become obstacles: planners route around them, robots never enter them, a robot inside waits,
  and a robot whose goal is blocked holds where it is until the cells clear. Unblocking some cells of a blocked
  region ends the log record of those cells only; the cells still blocked keep a record of their own.
* A **robot slows down**: it moves one cell every ``every`` steps.

A robot's task accumulates ``fault_wait_s`` for each second its robot is broken, held by a blocked cell or
slowed, and for each second it waits at (or is served by) a drop point that is down.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from mrsched.scheduling.base import Scheduler
from mrsched.sim.allocate import Allocation
from mrsched.sim.faults import OPEN, Fault, FaultBook
from mrsched.sim.robots import Transitions
from mrsched.sim.state import DropPoints, Fleet, PlanTriggers, TaskBook
from mrsched.sim.view import RobotState, Tally
from mrsched.world.scenario import Scenario

_CARRYING = (RobotState.LOADING, RobotState.HOLDING, RobotState.TO_DROP)
_NAMES = {"robot": "M", "slow": "M", "drop": "D"}
Emit = Callable[[dict[str, Any]], None]


class Disruptions:
    """Fault state and effects of one run (robots broken or slow, drop points down, cells blocked)."""

    def __init__(self, sc: Scenario, fleet: Fleet, drops: DropPoints, book: TaskBook, allocation: Allocation,
                 moves: Transitions, scheduler: Scheduler, triggers: PlanTriggers, count: Tally,
                 rng: np.random.Generator, emit: Emit) -> None:
        self.sc, self.grid = sc, sc.grid
        self.fleet, self.drops, self.book = fleet, drops, book
        self.allocation, self.moves, self.scheduler = allocation, moves, scheduler
        self.triggers, self.count, self.emit = triggers, count, emit
        self.faults = FaultBook(sc.faults, fleet.n, drops.n, rng)
        self.cell_blocked: frozenset[int] = frozenset()
        self._regions_dirty = False
        self._region_walls: frozenset[int] = frozenset()
        self._region_comp: list[int] = []
        # Whether faults can happen at all in this run (operators can always inject them: see operator_fault).
        self.may_fault = not sc.faults.none

    @property
    def active(self) -> bool:
        """Some fault is active now (the step skips fault work otherwise)."""
        return bool(self.faults.active)

    def held(self, r: int) -> bool:
        """Robot ``r`` may not move: it is stopped by a fault (:meth:`stopped`), or its goal is taken by a robot
        that is (it holds where it is rather than search, step after step, for a plan that cannot exist)."""
        if not self.faults.active:
            return False
        if self.stopped(r):
            return True
        o = self.fleet.occ[self.fleet.goal[r]]  # its goal is taken by a robot stopped by a fault
        return o >= 0 and o != r and self.stopped(o)

    def stopped(self, r: int) -> bool:
        """Robot ``r`` is broken, inside a blocked cell, or its goal is blocked, taken by a broken robot or cut off
        by broken robots and blocked cells (a parking cell behind a broken robot)."""
        fl = self.fleet
        if fl.broken[r] or fl.pos[r] in self.cell_blocked or fl.goal[r] in self.cell_blocked:
            return True
        o = fl.occ[fl.goal[r]]
        if o >= 0 and o != r and fl.broken[o]:
            return True
        comp = self._regions()
        return comp is not None and comp[fl.pos[r]] != comp[fl.goal[r]]

    def _regions(self) -> list[int] | None:
        """Connected regions of the free grid minus broken robots and blocked cells (None when there are none),
        labelled once per change of that set (``_regions_dirty``: a robot broke or was repaired, cells changed)."""
        if self._regions_dirty:
            self._regions_dirty = False
            fl = self.fleet
            walls = frozenset(fl.pos[o] for o in range(fl.n) if fl.broken[o]) | self.cell_blocked
            if walls == self._region_walls:
                return self._region_comp if walls else None
            g = self.grid
            comp = [-1] * g.size
            label = 0
            for c0 in range(g.size):
                if comp[c0] >= 0 or not g.free[c0] or c0 in walls:
                    continue
                comp[c0] = label
                stack = [c0]
                while stack:
                    c = stack.pop()
                    for nb in g.neighbors[c]:
                        if comp[nb] < 0 and nb not in walls:
                            comp[nb] = label
                            stack.append(nb)
                label += 1
            self._region_walls, self._region_comp = walls, comp
        return self._region_comp if self._region_walls else None

    def _changed_map(self, cause: str) -> None:
        self.triggers.fault(cause)
        self._regions_dirty = True

    # --- the faults phase ---------------------------------------------------------------------------------
    def apply(self, t: int) -> None:
        """Start and end the faults due now."""
        if not self.may_fault and not self.faults.active:
            return
        ends, starts = self.faults.due(t)
        self._close(ends, t)
        self._start_all(starts, t)

    def _close(self, ends: list[Fault], t: int) -> None:
        """End the effects of faults that ended, and write their ends into the log."""
        cells: list[Fault] = []
        for f in ends:
            self._end_effect(f, t)
            if f.kind == "cell":
                cells.append(f)
            else:
                self.faults.closed(f)
        self._close_cells(cells, t)

    def _close_cells(self, ended: list[Fault], t: int) -> None:
        """A blocked region's record ends when all its cells are free; freeing part of it ends the record of the
        freed cells and starts one, from the same start, for the cells still blocked."""
        log = self.faults.log
        by_event: dict[int, list[Fault]] = {}
        for f in ended:
            by_event.setdefault(f.event, []).append(f)
        for event, group in by_event.items():
            rest = sorted((f for f in self.faults.active.values() if f.kind == "cell" and f.event == event),
                          key=lambda f: f.target)
            if rest and 0 <= event < len(log):
                entry = log[event]
                log.append(dict(entry, cells=[list(self.grid.xy(f.target)) for f in rest], end_s=None))
                entry["cells"] = [list(self.grid.xy(f.target)) for f in sorted(group, key=lambda f: f.target)]
                for f in rest:
                    f.event = len(log) - 1
            for f in group:
                self.faults.closed(f)
            self.emit({"what": "fault_end", "t": float(t), "kind": "cell", "event": event})

    def _start_all(self, starts: list[Fault], t: int) -> None:
        cells: dict[int, list[Fault]] = {}
        fl = self.fleet
        for f in starts:
            if f.kind == "cell":
                cells.setdefault(f.event, []).append(f)
                continue
            self.faults.record(f, f"{_NAMES[f.kind]}{f.target + 1}")
            self._start_effect(f, t)
            self.emit({"what": "fault_start", "t": float(t), "kind": f.kind, "target": f.target})
        for group in cells.values():
            entry = self.faults.record(group[0], "cells", cells=[list(self.grid.xy(f.target)) for f in group])
            for f in group:
                f.event = len(self.faults.log) - 1
            self.count.cell_faults += 1
            self.cell_blocked = self.cell_blocked | {f.target for f in group}
            self._changed_map("cells")
            entry["robots_inside"] = [r for r in range(fl.n) if fl.pos[r] in self.cell_blocked]
            self.emit({"what": "fault_start", "t": float(t), "kind": "cell", "cells": entry["cells"]})

    def _start_effect(self, f: Fault, t: int) -> None:
        c, fl = self.count, self.fleet
        if f.kind == "robot":
            c.robot_faults += 1
            fl.broken[f.target] = True
            self._break_robot(f.target, t)
            self._changed_map("breakdown")
        elif f.kind == "drop":
            c.drop_faults += 1
            self.drops.down[f.target] = True
            self.scheduler.on_drop_status(f.target, False, float(t))
        elif f.kind == "slow":
            c.slowdowns += 1
            fl.slow_every[f.target] = f.every
            # the pace counts from the robot's last move, which may have been the step before: its first slow
            # move comes ``every`` steps after that at the earliest
            fl.next_move_t[f.target] = max(fl.next_move_t[f.target], t + f.every - 1)

    def _end_effect(self, f: Fault, t: int) -> None:
        fl = self.fleet
        if f.kind == "robot":
            r = f.target
            fl.broken[r] = False
            fl.changed.add(r)
            self._changed_map("repair")
        elif f.kind == "drop":
            self.drops.down[f.target] = False
            self.scheduler.on_drop_status(f.target, True, float(t))
        elif f.kind == "slow":
            fl.slow_every[f.target] = 1
            fl.next_move_t[f.target] = 0
        elif f.kind == "cell":
            self.cell_blocked = self.cell_blocked - {f.target}
            self._changed_map("cells")
        if f.kind != "cell":
            self.emit({"what": "fault_end", "t": float(t), "kind": f.kind, "target": f.target})

    # --- robot breakdown: nothing is lost ------------------------------------------------------------------
    def _take_back(self, r: int, k: int, t: int) -> None:
        """Robot ``r`` gives up task ``k``: its bay request or bay cell is released, the task is unstarted."""
        fl = self.fleet
        j = self.book.tasks[k].drop
        if r in self.drops.bay_requests[j]:
            self.drops.bay_requests[j].remove(r)
        if fl.slot[r] >= 0:
            self.moves.free_bay_cell(r, j)
            self.moves.grant_bays(j, t)
        rec = self.book.records[k]
        rec.start_s = rec.pickup_arrival_s = rec.loaded_s = rec.bay_granted_s = None
        fl.backlog[r] -= 1
        fl.cur_task[r] = -1
        fl.state[r] = RobotState.RETURNING
        fl.goal[r] = fl.parking[r]

    def _break_robot(self, r: int, t: int) -> None:
        fl = self.fleet
        fl.stand(r)
        queued = list(fl.queue[r])
        fl.queue[r].clear()
        fl.backlog[r] -= len(queued)
        st, k = fl.state[r], fl.cur_task[r]
        if k >= 0 and (st == RobotState.TO_PICKUP or (st in _CARRYING and self.sc.faults.carried_load
                                                      == "handover")):
            self._take_back(r, k, t)
            queued.insert(0, k)
        for q in queued:
            self.allocation.reallocate(q, t)

    # --- the executor's fault gate and the accounting ------------------------------------------------------
    def hold(self, want: list[int], t: int) -> None:
        """Cancel this step's moves of held, slowed, or blocked-cell-bound robots (they wait, not refused)."""
        fl, blocked = self.fleet, self.cell_blocked
        for r in range(fl.n):
            if want[r] < 0:
                continue
            if fl.broken[r] or fl.pos[r] in blocked or want[r] in blocked or t < fl.next_move_t[r]:
                want[r] = -1

    def account(self, t: int) -> None:
        """One second of fault-caused waiting for the tasks held up now."""
        fl, recs = self.fleet, self.book.records
        for r in range(fl.n):
            k = fl.cur_task[r]
            if k >= 0 and (fl.broken[r] or self.held(r) or t < fl.next_move_t[r]):
                recs[k].fault_wait_s += 1
        drops = self.drops
        for j, down in enumerate(drops.down):
            if down:
                for w in drops.waiting[j]:
                    recs[w.task].fault_wait_s += 1
                if drops.serving[j] >= 0:
                    recs[fl.cur_task[drops.serving[j]]].fault_wait_s += 1

    # --- the operator's faults -----------------------------------------------------------------------------
    def operator_fault(self, kind: str, targets: list[int], on: bool, t: int, who: str,
                       event: int) -> dict[str, Any]:
        """Start (``on``) or end operator faults of ``kind`` (robot | drop | cell) on checked ``targets`` now;
        what changed: ``{"changed": bool}`` and, for a robot that broke, its tasks that were re-allocated."""
        out: dict[str, Any] = {}
        if on:
            starts = [f for c in targets if (f := self.faults.begin(kind, c, t, OPEN, "operator", event=event,
                                                                   who=who)) is not None]
            before = (list(self.fleet.queue[targets[0]]), self.fleet.cur_task[targets[0]]) if kind == "robot" \
                else None
            self.may_fault = True
            self._start_all(starts, t)
            out["changed"] = bool(starts)
            if before is not None and starts:
                recs = self.book.records
                out["reallocated"] = [{"task": k, "from": targets[0], "to": recs[k].robot}
                                      for k in ([before[1]] if before[1] >= 0 else []) + before[0]
                                      if recs[k].robot != targets[0]]
        else:
            ends = [f for c in targets if (f := self.faults.end(kind, c, t)) is not None]
            self._close(ends, t)
            out["changed"] = bool(ends)
        return out

    def fault_log(self) -> list[dict[str, Any]] | None:
        """faults.json: every fault that happened (None when the run could have none)."""
        if not self.may_fault and not self.faults.log:
            return None
        return [dict(e) for e in self.faults.log]
