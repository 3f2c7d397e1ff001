"""Operator commands: what the supervisor console, the rosbridge services and replay may do to a run.

Each command is checked (bad robot, task, drop point or cell: one ``InputError`` line), applied now, between
two steps, and reported to the run's observers as an event. Fault commands and task moves are logged in
``log`` (operator.json); pins and orders are logged by the scheduler's override wrapper, hand assignments by
the allocation override. A command that changes nothing (closing a drop point that is already closed) answers
``changed: False`` and is not logged.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from mrsched.errors import InputError
from mrsched.scheduling.base import Scheduler
from mrsched.scheduling.override import OverrideScheduler
from mrsched.sim.allocate import Allocation
from mrsched.sim.disruption import Disruptions
from mrsched.sim.state import Fleet, TaskBook
from mrsched.tasks.override import OverrideAllocator
from mrsched.world.scenario import Scenario

_VERBS = {"robot": ("break", "repair"), "drop": ("close", "open"), "cells": ("block", "unblock")}
_KINDS = {"robot": "robot", "drop": "drop", "cells": "cell"}


class Operator:
    """The operator's commands on one run; ``log`` holds the fault commands and task moves applied."""

    def __init__(self, sc: Scenario, fleet: Fleet, book: TaskBook, faults: Disruptions, allocation: Allocation,
                 scheduler: Scheduler, clock: Callable[[], int], emit: Callable[[dict[str, Any]], None]) -> None:
        self.sc, self.fleet, self.book, self.faults = sc, fleet, book, faults
        self.allocation, self.scheduler = allocation, scheduler
        self.clock, self.emit = clock, emit
        self.log: list[dict[str, Any]] = []

    # --- faults ---------------------------------------------------------------------------------------
    def fault(self, kind: str, target: Any, on: bool, who: str = "operator") -> dict[str, Any]:
        """Break/repair a robot (``robot``, index), close/open a drop point (``drop``, index), or block/unblock
        cells (``cells``, ``[x, y]`` pairs). The log entry, with ``changed`` telling whether anything changed."""
        t = self.clock()
        if kind == "robot":
            targets = [check_index(target, self.fleet.n, "robot")]
        elif kind == "drop":
            targets = [check_index(target, len(self.sc.drops), "drop point")]
        elif kind == "cells":
            if isinstance(target, str | bytes) or not hasattr(target, "__iter__"):
                raise InputError(f"cells must be a list of [x, y] cells, got {target!r}")
            targets = [self._check_cell(c) for c in target]
            if not targets:
                raise InputError("cells must list at least one [x, y] cell")
        else:
            raise InputError(f"unknown fault kind {kind!r}; use robot, drop or cells")
        grid = self.sc.grid
        entry: dict[str, Any] = {"t": float(t), "who": who, "what": f"{_VERBS[kind][0 if on else 1]}_{kind}",
                                 "target": target if kind != "cells" else [list(grid.xy(c)) for c in targets]}
        out = self.faults.operator_fault(_KINDS[kind], targets, on, t, who, event=-(len(self.log) + 1))
        changed = out.pop("changed")
        entry.update(out)
        if changed:
            self.log.append(entry)
        self.emit(dict(entry, changed=changed))
        return dict(entry, changed=changed)

    def _check_cell(self, c: Any) -> int:
        g = self.sc.grid
        if (isinstance(c, str | bytes) or not isinstance(c, Sequence) or len(c) != 2
                or any(isinstance(a, bool) or not isinstance(a, int | float) or int(a) != a for a in c)):
            raise InputError(f"a cell must be [x, y] integers, got {c!r}")
        x, y = int(c[0]), int(c[1])
        if not (0 <= x < g.width and 0 <= y < g.height):
            raise InputError(f"cell [{x}, {y}] is off the {g.width}×{g.height} map")
        cell = y * g.width + x
        if not g.free[cell]:
            raise InputError(f"cell [{x}, {y}] is a wall")
        return cell

    # --- tasks ----------------------------------------------------------------------------------------
    def move_task(self, k: Any, robot: Any, who: str = "operator") -> dict[str, Any]:
        """Move queued task ``k`` to ``robot`` (same group), at the end of its queue."""
        fl, recs = self.fleet, self.book.records
        k = check_index(k, len(self.book.tasks), "task")
        robot = check_index(robot, fl.n, "robot")
        owner = recs[k].robot
        if owner < 0 or k not in fl.queue[owner]:
            raise InputError(f"task {k} is not waiting in a robot's queue (only queued tasks can be moved)")
        if fl.group[robot] != fl.group[owner]:
            raise InputError(f"robot M{robot + 1} is not in group {fl.group[owner] + 1} of task {k}")
        if robot != owner:
            fl.queue[owner].remove(k)
            fl.backlog[owner] -= 1
            fl.queue[robot].append(k)
            fl.backlog[robot] += 1
            rec = recs[k]
            rec.robot = robot
            rec.reallocations += 1
            self.allocation.count.reallocations += 1
        entry = {"t": float(self.clock()), "who": who, "what": "move_task", "task": k, "robot": robot, "from": owner}
        self.log.append(entry)
        self.emit(dict(entry, changed=robot != owner))
        return dict(entry, changed=robot != owner)

    def assign(self, task: Any, robot: Any, who: str = "operator") -> dict[str, Any]:
        """Assign released, unstarted task ``task`` to ``robot`` (0-based): a held task goes to ``robot`` at its
        next offer, a queued one moves to the end of ``robot``'s queue now. Needs the allocation override."""
        ov = self._allocation_override("assign")
        fl, book = self.fleet, self.book
        k = _index(task, len(book.tasks), "task")
        r = _index(robot, fl.n, "robot")
        tk = book.tasks[k]
        t = float(self.clock())
        if k >= book.next_task:
            when = "as others finish" if self.sc.arrival == "closed" else f"at t={tk.created_s:g} s"
            raise InputError(f"task {k} is not released yet ({when}; now t={int(t)} s)")
        group = fl.group[r]
        if group != tk.pickup:
            names = [g.name for g in self.sc.groups]
            raise InputError(f"robot M{r + 1} is in group {names[group]}, task {k} needs group {names[tk.pickup]}")
        if book.is_held(k):
            ov.assign_held(k, r, who, t)
            out = {"what": "assign", "task": k, "robot": r, "from": -1, "who": who, "t": t}
            self.emit(dict(out, changed=True))
            return out
        owner = book.records[k].robot
        if owner < 0 or k not in fl.queue[owner]:
            state = "done" if book.records[k].transfer_end_s is not None else f"started by M{owner + 1}"
            raise InputError(f"task {k} is {state}; only a released task not yet started can be assigned")
        if r != owner:
            self.move_task(k, r, who=who)
        ov.moved(k, r, owner, who, t)
        out = {"what": "assign", "task": k, "robot": r, "from": owner, "who": who, "t": t}
        self.emit(dict(out, changed=r != owner))
        return out

    def hold_arrivals(self, seconds: Any, who: str = "operator") -> float:
        """Hold each arriving task for up to ``seconds`` (0: off) before the allocator decides."""
        s = self._allocation_override("hold_arrivals").set_hold(seconds)
        self.emit({"what": "hold_arrivals", "t": float(self.clock()), "seconds": s, "who": who})
        return s

    # --- drop-point scheduling ------------------------------------------------------------------------
    def pin(self, drop: Any, robot: Any, who: str = "operator") -> None:
        """Serve ``robot`` next at ``drop`` (applied at that drop point's next service where it waits)."""
        t = float(self.clock())
        self._scheduler_override("pin").pin(drop, robot, who=who, t=t)
        self.emit({"what": "pin", "t": t, "drop": drop, "robot": robot, "who": who})

    def set_order(self, drop: Any, kappa: Sequence[int], services: int | None = None,
                  who: str = "operator") -> None:
        """Serve ``drop`` by group order ``kappa`` for the next ``services`` services (None: until cleared)."""
        t = float(self.clock())
        self._scheduler_override("order").set_order(drop, kappa, services, who=who, t=t)
        self.emit({"what": "order", "t": t, "drop": drop, "kappa": list(kappa), "services": services, "who": who})

    def clear(self, drop: Any = None, who: str = "operator") -> None:
        """Drop the pins and the order of ``drop`` (of every drop point if None)."""
        t = float(self.clock())
        self._scheduler_override("clear").clear(drop, who=who, t=t)
        self.emit({"what": "clear", "t": t, "drop": drop, "who": who})

    def _scheduler_override(self, what: str) -> OverrideScheduler:
        if not isinstance(self.scheduler, OverrideScheduler):
            raise InputError(f"command {what!r} needs a run with the override wrapper (a supervised run)")
        return self.scheduler

    def _allocation_override(self, what: str) -> OverrideAllocator:
        ov = self.allocation.allocator
        if not isinstance(ov, OverrideAllocator):
            raise InputError(f"command {what!r} needs a run with the allocation override (a supervised run)")
        return ov


def check_index(v: Any, n: int, what: str) -> int:
    """``v`` as an index in [0, n); InputError naming ``what`` otherwise."""
    if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v or not 0 <= v < n:
        raise InputError(f"{what} must be an index in [0, {n}), got {v!r}")
    return int(v)


def _index(v: Any, n: int, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v:
        raise InputError(f"{what} must be an integer index, got {v!r}")
    if not 0 <= v < n:
        raise InputError(f"no robot M{int(v) + 1} (M1–M{n})" if what == "robot" else
                         f"no task {int(v)} (tasks 0–{n - 1})")
    return int(v)
