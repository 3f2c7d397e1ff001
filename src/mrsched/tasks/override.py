"""Human override of allocation: an operator's hand assignments on top of any Allocator (docs/design.md §4, §8).

The allocation twin of :mod:`mrsched.scheduling.override`. The supervisor console (a server thread) may

* ``assign(task, robot)`` — give a released task that has not started to ``robot``, which must be of the task's
  group Ψ. A task the wrapper holds back is given to ``robot`` when the engine next offers it (the next
  second); a task already in a robot's queue is moved to the end of ``robot``'s queue
  (``Simulation.assign`` does both, with the checks: sim/operator.py).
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
from typing import Any

from mrsched.errors import InputError
from mrsched.tasks.allocation import Allocator, Bidder
from mrsched.types import Task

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


__all__ = ["HOLD", "OverrideAllocator"]
