"""Human override of allocation: an operator's hand assignments on top of any Allocator (docs/design.md §4, §8).

The allocation twin of :mod:`mrsched.scheduling.override`. The supervisor console (a server thread) may

* ``assign(task, robot)`` — give a released task that has not started to ``robot``, which must be of the task's
  group Ψ. A task the wrapper holds back is given to ``robot`` when the engine next offers it (the next
  second); a task already in a robot's queue is moved to the end of ``robot``'s queue
  (:func:`assign_task` does both, with the checks).
* ``set_hold(seconds)`` — hold each arriving task back for up to ``seconds`` (0: off) before the base
  allocator decides, so the operator has time to assign it. Held tasks wait in the engine's ``held_tasks``;
  the engine offers them again every second (an allocator answers robot -1 to hold).

Otherwise the wrapper delegates. The base allocator is asked once per task, when the task is decided, by hand
or not, so its state (the demand-aware auction's counts) evolves as if alone, and every assignment is logged
with the robot the base allocator would have chosen (``applied_overrides()``, JSON-able dicts saved in
overrides.json beside the scheduler's). Commands and allocations are serialised by one lock.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from mrsched.errors import InputError
from mrsched.tasks.allocation import Allocator, Bidder
from mrsched.types import Task

if TYPE_CHECKING:
    from mrsched.sim.engine import Simulation

HOLD = -1  # the robot an allocator names to hold a task back


class OverrideAllocator(Allocator):
    """Applies an operator's assignments (and an optional hold of arrivals) on top of ``base``, logging each."""

    def __init__(self, base: Allocator) -> None:
        self.base = base
        self.name = f"override({base.name})"
        self.hold_s = 0.0
        self._lock = threading.RLock()
        self._assigned: dict[int, dict[str, Any]] = {}  # task id -> the pending assign command
        self._decided: set[int] = set()  # tasks allocated once (a re-auction after a fault is never held)
        self.log: list[dict[str, Any]] = []

    def allocate(self, task: Task, bidders: Sequence[Bidder], t: float) -> tuple[int, float]:
        """The assigned robot if the operator named one, hold (robot -1) while in the hold window, else base's."""
        with self._lock:
            cmd = self._assigned.pop(task.id, None)
            first = task.id not in self._decided
            if cmd is None and first and self.hold_s > 0 and t < task.created_s + self.hold_s:
                return HOLD, float("inf")
            base_robot, bid = self.base.allocate(task, bidders, t)
            self._decided.add(task.id)
            if cmd is None:
                return base_robot, bid
            self._logged(cmd, task.id, cmd["robot"], base_robot, t, previous=-1)
            return int(cmd["robot"]), bid

    def applied_overrides(self) -> list[dict[str, Any]]:
        """Every assignment applied so far, with the base allocator's own choice."""
        with self._lock:
            return list(self.log)

    def pending(self) -> dict[str, Any]:
        """The hold window and the assignments waiting for their task's next offer."""
        with self._lock:
            return {"hold_s": self.hold_s, "assigned": {str(k): c["robot"] for k, c in self._assigned.items()}}

    # -- operator commands (under the caller's run lock, between two steps) ---------------------------------
    def assign_held(self, task: int, robot: int, who: str, t: float) -> None:
        """Give held task ``task`` to ``robot`` at its next offer (the caller checked both)."""
        with self._lock:
            self._assigned[int(task)] = {"what": "assign", "robot": int(robot), "who": str(who), "t": float(t)}

    def moved(self, task: int, robot: int, previous: int, who: str, t: float) -> None:
        """Log a queued task moved by hand from ``previous`` (the allocator's choice) to ``robot``."""
        with self._lock:
            self._logged({"what": "assign", "who": str(who), "t": float(t)}, task, robot, previous, t,
                         previous=previous)

    def set_hold(self, seconds: Any) -> float:
        """Hold each arriving task for up to ``seconds`` (0: off) before the base allocator decides."""
        if isinstance(seconds, bool) or not isinstance(seconds, int | float) or not 0 <= seconds <= 3600:
            raise InputError(f"hold must be a number of seconds in [0, 3600], got {seconds!r}")
        with self._lock:
            self.hold_s = float(seconds)
            return self.hold_s

    def _logged(self, cmd: dict[str, Any], task: int, robot: int, base_robot: int, t: float, *,
                previous: int) -> None:
        self.log.append({
            "t": float(t), "who": cmd["who"], "what": "assign", "task": int(task), "robot": int(robot),
            "base_robot": int(base_robot),  # what the allocator chose (or had chosen, for a queued task)
            "from": int(previous),  # -1: the task was held, not yet in a queue
            "overrode": int(robot) != int(base_robot), "commanded_t": cmd["t"],
        })


def assign_task(sim: Simulation, task: Any, robot: Any, who: str = "operator") -> dict[str, Any]:
    """Assign released, unstarted task ``task`` to ``robot`` (0-based) in ``sim``; InputError in one line else.

    ``sim.auction`` must be an :class:`OverrideAllocator` (a supervised run). A held task goes to ``robot`` at
    its next offer; a queued one moves to the end of ``robot``'s queue now.
    """
    ov = sim.auction
    if not isinstance(ov, OverrideAllocator):
        raise InputError("assign needs a run with the allocation override (a supervised run)")
    k = _index(task, len(sim.tasks), "task")
    r = _index(robot, sim.n, "robot")
    tk = sim.tasks[k]
    if k >= sim.next_task:
        raise InputError(f"task {k} is not released yet (at t={tk.created_s:g} s; now t={sim.t} s)")
    group = sim.robot_group[r]
    if group != tk.pickup:
        names = [g.name for g in sim.scenario.groups]
        raise InputError(f"robot M{r + 1} is in group {names[group]}, task {k} needs group {names[tk.pickup]}")
    t = float(sim.t)
    if any(h.id == k for h in sim.held_tasks):
        ov.assign_held(k, r, who, t)
        return {"what": "assign", "task": k, "robot": r, "from": -1, "who": who, "t": t}
    owner = sim.records[k].robot
    if owner < 0 or k not in sim.queue[owner]:
        state = "done" if sim.records[k].transfer_end_s is not None else f"started by M{owner + 1}"
        raise InputError(f"task {k} is {state}; only a released task not yet started can be assigned")
    if r != owner:
        sim.move_task(k, r, who=who)
    ov.moved(k, r, owner, who, t)
    return {"what": "assign", "task": k, "robot": r, "from": owner, "who": who, "t": t}


def _index(v: Any, n: int, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v:
        raise InputError(f"{what} must be an integer index, got {v!r}")
    if not 0 <= v < n:
        raise InputError(f"no robot M{int(v) + 1} (M1–M{n})" if what == "robot" else
                         f"no task {int(v)} (tasks 0–{n - 1})")
    return int(v)


__all__ = ["HOLD", "OverrideAllocator", "assign_task"]
