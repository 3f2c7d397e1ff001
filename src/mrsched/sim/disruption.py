"""What faults do to a run (docs/design.md §2; issue 10): the Simulation's fault effects, kept apart from its
step loop. A mix-in of :class:`~mrsched.sim.engine.Simulation`; it reads and writes the engine's state.

* A **mobile robot breaks down**: it stays in its cell as an obstacle until repaired. Its queued tasks go back
  to the auction among the working robots of its group, and so does a task it is driving to pick up. A load it
  carries waits for the repair (``carried_load = "wait"``, the default) or, with ``"handover"``, is given back
  to its pickup point and re-auctioned: the robot that wins it loads it at its own loading cell. A robot in a
  bay or being served is served as usual. Either way nothing is lost: every task stays with exactly one robot.
* A **fixed-base robot goes down**: its drop point serves nobody; a transfer in progress pauses. Robots keep
  waiting in the bay or hold before entering it. The scheduler is told (``Scheduler.on_drop_status``).
* **Blocked cells** become obstacles: planners route around them, robots never enter them, a robot inside waits,
  and a robot whose goal is blocked holds where it is until the cells clear.
* A **robot slows down**: it moves one cell every ``every`` steps.

A robot's task accumulates ``fault_wait_s`` for each second its robot is broken, held by a blocked cell or
slowed, and for each second it waits at (or is served by) a drop point that is down.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from mrsched.errors import InputError
from mrsched.sim.faults import OPEN, Fault, FaultBook
from mrsched.sim.view import RobotState
from mrsched.tasks.allocation import Bidder

if TYPE_CHECKING:
    from mrsched.sim.engine import Simulation

_CARRYING = (RobotState.LOADING, RobotState.HOLDING, RobotState.TO_DROP)
_NAMES = {"robot": "M", "slow": "M", "drop": "D"}


class Disruptions:
    """Fault state and effects of a Simulation (robots broken or slow, drop points down, cells blocked)."""

    def init_disruptions(self: Simulation, rng: np.random.Generator) -> None:
        n, nd = self.n, len(self.scenario.drops)
        self.book = FaultBook(self.scenario.faults, n, nd, rng)
        self.broken = [False] * n
        self.slow_every = [1] * n
        self._next_move_t = [0] * n
        self.drop_down = [False] * nd
        self.cell_blocked: frozenset[int] = frozenset()
        self._replan_all = False
        self._regions_dirty = False
        self._region_walls: frozenset[int] = frozenset()
        self._region_comp: list[int] = []
        self.operator_log: list[dict[str, Any]] = []
        # Whether faults can happen at all in this run (operators can always inject them: see inject_fault).
        self._may_fault = not self.scenario.faults.none

    @property
    def faulty(self) -> bool:
        """Some fault is active now (the step loop skips fault work otherwise)."""
        return bool(self.book.active)

    def held(self, r: int) -> bool:
        """Robot ``r`` may not move: it is stopped by a fault (:meth:`_stopped`), or its goal is taken by a robot
        that is (it holds where it is rather than search, step after step, for a plan that cannot exist)."""
        if not self.book.active:
            return False
        if self._stopped(r):
            return True
        o = self.occ[self.goal[r]]  # its goal is taken by a robot stopped by a fault
        return o >= 0 and o != r and self._stopped(o)

    def _stopped(self: Simulation, r: int) -> bool:
        """Robot ``r`` is broken, inside a blocked cell, or its goal is blocked, taken by a broken robot or cut off
        by broken robots and blocked cells (a parking cell behind a broken robot)."""
        if self.broken[r] or self.pos[r] in self.cell_blocked or self.goal[r] in self.cell_blocked:
            return True
        o = self.occ[self.goal[r]]
        if o >= 0 and o != r and self.broken[o]:
            return True
        comp = self._regions()
        return comp is not None and comp[self.pos[r]] != comp[self.goal[r]]

    def _regions(self: Simulation) -> list[int] | None:
        """Connected regions of the free grid minus broken robots and blocked cells (None when there are none),
        labelled once per change of that set (``_regions_dirty``: a robot broke or was repaired, cells changed)."""
        if self._regions_dirty:
            self._regions_dirty = False
            walls = frozenset(self.pos[o] for o in range(self.n) if self.broken[o]) | self.cell_blocked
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

    # --- the fault book's transitions -----------------------------------------------------------------------
    def apply_faults(self: Simulation) -> None:
        """Start and end the faults due now."""
        if not self._may_fault and not self.book.active:
            return
        ends, starts = self.book.due(self.t)
        for f in ends:
            self._end_effect(f)
            self.book.closed(f)
        self._start_all(starts)

    def _start_all(self: Simulation, starts: list[Fault]) -> None:
        cells: dict[int, list[Fault]] = {}
        for f in starts:
            if f.kind == "cell":
                cells.setdefault(f.event, []).append(f)
                continue
            self.book.record(f, f"{_NAMES[f.kind]}{f.target + 1}")
            self._start_effect(f)
        for group in cells.values():
            entry = self.book.record(group[0], "cells", cells=[list(self.grid.xy(f.target)) for f in group])
            for f in group:
                f.event = len(self.book.log) - 1
            self.count.cell_faults += 1
            self.cell_blocked = self.cell_blocked | {f.target for f in group}
            self._replan_all = self._regions_dirty = True
            self._why.add("cells")
            entry["robots_inside"] = [r for r in range(self.n) if self.pos[r] in self.cell_blocked]

    def _start_effect(self: Simulation, f: Fault) -> None:
        c = self.count
        if f.kind == "robot":
            c.robot_faults += 1
            self.broken[f.target] = True
            self._break_robot(f.target)
            self._replan_all = self._regions_dirty = True
            self._why.add("breakdown")
        elif f.kind == "drop":
            c.drop_faults += 1
            self.drop_down[f.target] = True
            self.scheduler.on_drop_status(f.target, False, float(self.t))
        elif f.kind == "slow":
            c.slowdowns += 1
            self.slow_every[f.target] = f.every
            # the pace counts from the robot's last move, which may have been the step before: its first slow
            # move comes ``every`` steps after that at the earliest
            self._next_move_t[f.target] = max(self._next_move_t[f.target], self.t + f.every - 1)

    def _end_effect(self: Simulation, f: Fault) -> None:
        if f.kind == "robot":
            r = f.target
            self.broken[r] = False
            self._changed.add(r)
            self._replan_all = self._regions_dirty = True
            self._why.add("repair")
        elif f.kind == "drop":
            self.drop_down[f.target] = False
            self.scheduler.on_drop_status(f.target, True, float(self.t))
        elif f.kind == "slow":
            self.slow_every[f.target] = 1
            self._next_move_t[f.target] = 0
        elif f.kind == "cell":
            self.cell_blocked = self.cell_blocked - {f.target}
            self._replan_all = self._regions_dirty = True
            self._why.add("cells")

    # --- robot breakdown: nothing is lost ---------------------------------------------------------------------
    def bidders(self: Simulation, group: int) -> list[Bidder]:
        """The auction's bidders for a task of ``group``: its working robots (all of them if none works)."""
        robots = self.group_robots[group]
        working = [r for r in robots if not self.broken[r]] if self.book.active else robots
        return [self._bidder(r) for r in (working or robots)]

    def _reallocate(self: Simulation, k: int) -> int:
        """Put task ``k`` (in nobody's queue now) back to auction; returns the robot that wins it."""
        task = self.tasks[k]
        robot, _bid = self.auction.allocate(task, self.bidders(task.pickup), float(self.t))
        rec = self.records[k]
        rec.robot = robot
        rec.reallocations += 1
        self.count.reallocations += 1
        self.queue[robot].append(k)
        self.backlog[robot] += 1
        return robot

    def _take_back(self: Simulation, r: int, k: int) -> None:
        """Robot ``r`` gives up task ``k``: its bay request or bay cell is released, the task is unstarted."""
        j = self.tasks[k].drop
        if r in self.bay_requests[j]:
            self.bay_requests[j].remove(r)
        if self.slot[r] >= 0:
            self.bay_free[j].append(self.slot[r])
            self.bay_free[j].sort()
            self.slot[r] = -1
            self._grant_bays(j)
        rec = self.records[k]
        rec.start_s = rec.pickup_arrival_s = rec.loaded_s = rec.bay_granted_s = None
        self.backlog[r] -= 1
        self.cur_task[r] = -1
        self.state[r] = RobotState.RETURNING
        self.goal[r] = self.parking[r]

    def _break_robot(self: Simulation, r: int) -> None:
        self.path[r], self.pidx[r] = [self.pos[r]], 0
        queued = list(self.queue[r])
        self.queue[r].clear()
        self.backlog[r] -= len(queued)
        st, k = self.state[r], self.cur_task[r]
        if k >= 0 and (st == RobotState.TO_PICKUP or (st in _CARRYING and self.scenario.faults.carried_load
                                                      == "handover")):
            self._take_back(r, k)
            queued.insert(0, k)
        for q in queued:
            self._reallocate(q)

    def hold_faulted(self: Simulation, want: list[int]) -> None:
        """Cancel this step's moves of held, slowed, or blocked-cell-bound robots (they wait, not refused)."""
        t, blocked = self.t, self.cell_blocked
        for r in range(self.n):
            if want[r] < 0:
                continue
            if self.broken[r] or self.pos[r] in blocked or want[r] in blocked or t < self._next_move_t[r]:
                want[r] = -1

    def account_faults(self: Simulation) -> None:
        """One second of fault-caused waiting for the tasks held up now."""
        recs, t = self.records, self.t
        for r in range(self.n):
            k = self.cur_task[r]
            if k >= 0 and (self.broken[r] or self.held(r) or t < self._next_move_t[r]):
                recs[k].fault_wait_s += 1
        for j, down in enumerate(self.drop_down):
            if down:
                for w in self.waiting[j]:
                    recs[w.task].fault_wait_s += 1
                if self.serving[j] >= 0:
                    recs[self.cur_task[self.serving[j]]].fault_wait_s += 1

    # --- the operator (supervisor console, rosbridge) ---------------------------------------------------------
    def inject_fault(self: Simulation, kind: str, target: Any, on: bool, who: str = "operator") -> dict[str, Any]:
        """Break/repair a robot (``robot``, index), close/open a drop point (``drop``, index), or block/unblock
        cells (``cells``, cell indices). Applied now, between steps; logged in ``operator_log``."""
        t = self.t
        if kind == "robot":
            targets = [self._check_index(target, self.n, "robot")]
            fkind = "robot"
        elif kind == "drop":
            targets = [self._check_index(target, len(self.scenario.drops), "drop point")]
            fkind = "drop"
        elif kind == "cells":
            targets = [self._check_cell(c) for c in target]
            fkind = "cell"
        else:
            raise InputError(f"unknown fault kind {kind!r}; use robot, drop or cells")
        verb = {"robot": ("break", "repair"), "drop": ("close", "open"), "cells": ("block", "unblock")}[kind]
        entry = {"t": float(t), "who": who, "what": f"{verb[0 if on else 1]}_{kind}",
                 "target": target if kind != "cells" else [list(self.grid.xy(c)) for c in targets]}
        if on:
            event = -(len(self.operator_log) + 1)
            starts = [f for c in targets if (f := self.book.begin(fkind, c, t, OPEN, "operator", event=event,
                                                                   who=who)) is not None]
            before = (list(self.queue[targets[0]]), self.cur_task[targets[0]]) if kind == "robot" else None
            self._may_fault = True
            self._start_all(starts)
            if before is not None:
                entry["reallocated"] = [{"task": k, "from": targets[0], "to": self.records[k].robot}
                                        for k in ([before[1]] if before[1] >= 0 else []) + before[0]
                                        if self.records[k].robot != targets[0]]
        else:
            for c in targets:
                f = self.book.end(fkind, c, t)
                if f is not None:
                    self._end_effect(f)
                    self.book.closed(f)
        self.operator_log.append(entry)
        return entry

    def move_task(self: Simulation, k: int, robot: int, who: str = "operator") -> dict[str, Any]:
        """Move queued task ``k`` to ``robot`` (same group), at the end of its queue; logged in ``operator_log``."""
        k = self._check_index(k, len(self.tasks), "task")
        robot = self._check_index(robot, self.n, "robot")
        owner = self.records[k].robot
        if owner < 0 or k not in self.queue[owner]:
            raise InputError(f"task {k} is not waiting in a robot's queue (only queued tasks can be moved)")
        if self.robot_group[robot] != self.robot_group[owner]:
            raise InputError(f"robot M{robot + 1} is not in group {self.robot_group[owner] + 1} of task {k}")
        if robot != owner:
            self.queue[owner].remove(k)
            self.backlog[owner] -= 1
            self.queue[robot].append(k)
            self.backlog[robot] += 1
            rec = self.records[k]
            rec.robot = robot
            rec.reallocations += 1
            self.count.reallocations += 1
        entry = {"t": float(self.t), "who": who, "what": "move_task", "task": k, "robot": robot, "from": owner}
        self.operator_log.append(entry)
        return entry

    def _check_index(self, v: Any, n: int, what: str) -> int:
        if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v or not 0 <= v < n:
            raise InputError(f"{what} must be an index in [0, {n}), got {v!r}")
        return int(v)

    def _check_cell(self: Simulation, c: Any) -> int:
        g = self.grid
        x, y = c
        if not (0 <= x < g.width and 0 <= y < g.height):
            raise InputError(f"cell [{x}, {y}] is off the {g.width}×{g.height} map")
        cell = y * g.width + x
        if not g.free[cell]:
            raise InputError(f"cell [{x}, {y}] is a wall")
        return cell

    # --- accounting ------------------------------------------------------------------------------------
    def fault_log(self: Simulation) -> list[dict[str, Any]] | None:
        """faults.json: every fault that happened (None when the run could have none)."""
        if not self._may_fault and not self.book.log:
            return None
        return [dict(e) for e in self.book.log]

    def tasks_lost(self: Simulation) -> int:
        """Released tasks that are neither done nor held by exactly one robot (queue or current task): always 0."""
        held: dict[int, int] = {}
        for r in range(self.n):
            for k in [*self.queue[r], *([self.cur_task[r]] if self.cur_task[r] >= 0 else [])]:
                held[k] = held.get(k, 0) + 1
        for task in self.held_tasks:  # held back by the allocator for the operator (tasks/override.py)
            held[task.id] = held.get(task.id, 0) + 1
        return sum(1 for k in range(self.next_task) if self.records[k].transfer_end_s is None and held.get(k) != 1)

    def unfinished(self: Simulation) -> list[dict[str, Any]]:
        """Each task not done yet, with where it is and why it is not done."""
        out = []
        for k in range(len(self.tasks)):
            rec = self.records[k]
            if rec.done:
                continue
            r = rec.robot
            if k >= self.next_task:
                reason = "not released yet"
            elif r < 0:
                reason = "never allocated"
            elif self.cur_task[r] != k:
                reason = f"queued behind task {self.cur_task[r]} at M{r + 1}" + (" (broken)" if self.broken[r] else "")
            else:
                st = self.state[r]
                j = self.tasks[k].drop
                reason = f"M{r + 1} {st.label}"
                if self.broken[r]:
                    reason += ", robot broken"
                if self.drop_down[j] and st in (RobotState.IN_BAY, RobotState.SERVING, RobotState.HOLDING):
                    reason += f", D{j + 1} down"
                if self.held(r) and not self.broken[r]:
                    reason += ", held by blocked cells"
            out.append({"task": k, "robot": r, "reason": reason})
        return out
