"""Human override: a wrapper applying a supervisor's commands on top of any scheduler (docs/design.md §5, §8).

Beyond the paper, whose human is "on the loop": the supervisor console (a server thread) may, per drop point,

* ``pin(drop, robot)`` — serve ``robot`` next at ``drop``. It applies at the first service of that drop point
  where the robot is waiting and stays pending until then or until cleared. Several pins at one drop point
  apply in the order given (the earliest-pinned robot that is waiting goes first).
* ``set_order(drop, kappa, services)`` — a priority order over groups for the next ``services`` services
  (``None``: until cleared), applied like Algorithm 1: robots of listed groups group by group in that order,
  FCFS inside a group. A service where no waiting robot belongs to a listed group is left to the base
  scheduler and does not count. A pin beats an order; a service decided by a pin does not count either.
* ``clear(drop)`` — drop the pins and the order of ``drop`` (``None``: of every drop point).

Otherwise the wrapper delegates. The base scheduler is asked at every service, overridden or not, so that its
state evolves as if alone, and every applied override is logged with the base scheduler's own choice at that
moment (``log``, a list of JSON-able dicts). Commands and services are serialised by one lock.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import Any

import numpy as np

from mrsched.errors import InputError
from mrsched.scheduling.base import Scheduler, SchedulerContext, WaitingRobot
from mrsched.scheduling.darts import darts_order
from mrsched.types import Task


class OverrideScheduler(Scheduler):
    """Applies supervisor pins and priority orders on top of ``base``, logging each against base's choice."""

    name = "override"

    def __init__(self, base: Scheduler) -> None:
        self.base = base
        self.name = f"override({base.name})"  # type: ignore[misc]
        self._lock = threading.RLock()
        self.ctx: SchedulerContext | None = None  # type: ignore[assignment]
        self._pins: dict[int, list[dict[str, Any]]] = {}
        self._orders: dict[int, dict[str, Any]] = {}
        self.log: list[dict[str, Any]] = []
        self.commands: list[dict[str, Any]] = []

    # -- the Scheduler interface -------------------------------------------------------------------------
    def reset(self, ctx: SchedulerContext, rng: np.random.Generator) -> None:
        """Start a run: reset the base scheduler and forget pending commands and the log."""
        with self._lock:
            super().reset(ctx, rng)
            self.base.reset(ctx, rng)
            self._pins.clear()
            self._orders.clear()
            self.log = []
            self.commands = []

    def on_task_allocated(self, task: Task, group: int, t: float) -> None:
        """Pass the environment's feedback to the base scheduler."""
        self.base.on_task_allocated(task, group, t)

    def on_demand_shift(self, true_p: Sequence[float]) -> None:
        """Pass a change of the true demand on to the base scheduler (the oracle uses it)."""
        self.base.on_demand_shift(true_p)

    def on_drop_status(self, drop: int, up: bool, t: float) -> None:
        """Tell the base scheduler that a fixed-base robot went down or came back."""
        self.base.on_drop_status(drop, up, t)

    def applied_overrides(self) -> list[dict[str, Any]]:
        """Every override applied so far, with the base scheduler's own choice at that moment."""
        with self._lock:
            return list(self.log)

    def choose(self, drop: int, waiting: Sequence[WaitingRobot], t: float) -> WaitingRobot | None:
        """Apply a pending pin, else a live order, else the base scheduler's choice (None: it idles); log overrides."""
        with self._lock:
            base_choice = self.base.choose(drop, waiting, t)
            pins = self._pins.get(drop, [])
            by_robot = {w.robot: w for w in waiting}
            for i, pin in enumerate(pins):
                if pin["robot"] in by_robot:
                    del pins[i]
                    return self._applied(pin, drop, by_robot[pin["robot"]], base_choice, t)
            order = self._orders.get(drop)
            if order is not None:
                listed = set(order["kappa"])
                if any(w.group in listed for w in waiting):
                    chosen = darts_order(waiting, order["kappa"])[0]
                    if order["remaining"] is not None:
                        order["remaining"] -= 1
                        if order["remaining"] <= 0:
                            del self._orders[drop]
                    return self._applied(order, drop, chosen, base_choice, t)
            return base_choice

    def snapshot(self) -> dict[str, Any]:
        """The base scheduler's snapshot plus the pending pins and orders per drop point."""
        with self._lock:
            out = dict(self.base.snapshot())
            out["overrides"] = {
                "pins": {str(d): [p["robot"] for p in ps] for d, ps in self._pins.items() if ps},
                "orders": {
                    str(d): {"kappa": list(o["kappa"]), "remaining": o["remaining"]}
                    for d, o in self._orders.items()
                },
                "applied": len(self.log),
            }
            return out

    # -- supervisor commands (any thread) ----------------------------------------------------------------
    def pin(self, drop: int, robot: int, who: str = "supervisor", t: float | None = None) -> None:
        """Serve ``robot`` next at ``drop`` as soon as it is waiting there; pending until then or cleared."""
        drop, robot = self._check_drop(drop), self._check_robot(robot)
        with self._lock:
            cmd = {"what": "pin", "drop": drop, "robot": robot, "who": str(who), "t": t}
            self._pins.setdefault(drop, []).append(cmd)
            self.commands.append(dict(cmd))

    def set_order(
        self,
        drop: int,
        kappa: Sequence[int],
        services: int | None = None,
        who: str = "supervisor",
        t: float | None = None,
    ) -> None:
        """Serve ``drop`` by group order ``kappa`` for the next ``services`` services (None: till cleared)."""
        drop = self._check_drop(drop)
        order = self._check_kappa(kappa)
        if services is not None and (int(services) != services or services < 1):
            raise InputError(f"services must be a positive integer or None, got {services!r}")
        with self._lock:
            n = None if services is None else int(services)
            cmd = {"what": "order", "drop": drop, "kappa": order, "services": n, "who": str(who), "t": t}
            self._orders[drop] = {**cmd, "remaining": n}
            self.commands.append(dict(cmd, kappa=list(order)))

    def clear(self, drop: int | None = None, who: str = "supervisor", t: float | None = None) -> None:
        """Forget the pending pins and order of ``drop`` (of every drop point if ``None``)."""
        d = None if drop is None else self._check_drop(drop)
        with self._lock:
            if d is None:
                self._pins.clear()
                self._orders.clear()
            else:
                self._pins.pop(d, None)
                self._orders.pop(d, None)
            self.commands.append({"what": "clear", "drop": d, "who": str(who), "t": t})

    def pending(self, drop: int) -> dict[str, Any]:
        """What is pending at ``drop``: pinned robots in order and the live order (or None)."""
        with self._lock:
            o = self._orders.get(drop)
            return {
                "pins": [p["robot"] for p in self._pins.get(drop, [])],
                "order": None if o is None else {"kappa": list(o["kappa"]), "remaining": o["remaining"]},
            }

    # -- helpers ---------------------------------------------------------------------------------------
    def _applied(
        self, cmd: dict[str, Any], drop: int, chosen: WaitingRobot, base_choice: WaitingRobot | None, t: float
    ) -> WaitingRobot:
        entry = {
            "t": float(t),
            "who": cmd["who"],
            "what": cmd["what"],
            "drop": int(drop),
            "robot": int(chosen.robot),
            "task": int(chosen.task),
            "group": int(chosen.group),
            "base_robot": -1 if base_choice is None else int(base_choice.robot),  # -1: the base would idle
            "base_task": -1 if base_choice is None else int(base_choice.task),
            "overrode": base_choice is None or chosen.robot != base_choice.robot,
            "commanded_t": cmd["t"],
        }
        if cmd["what"] == "order":
            entry["kappa"] = list(cmd["kappa"])
            entry["remaining"] = cmd.get("remaining")
        self.log.append(entry)
        return chosen

    def _check_drop(self, drop: int) -> int:
        if int(drop) != drop or drop < 0 or (self.ctx is not None and drop >= self.ctx.n_drops):
            n = "?" if self.ctx is None else self.ctx.n_drops
            if self.ctx is not None and int(drop) == drop:
                raise InputError(f"no drop point D{int(drop) + 1} (D1–D{n}; index {int(drop)}, 0-based)")
            raise InputError(f"drop must be a drop-point index in [0, {n}), got {drop!r}")
        return int(drop)

    def _check_robot(self, robot: int) -> int:
        n = None if self.ctx is None else len(self.ctx.robot_group)
        if int(robot) != robot or robot < 0 or (n is not None and robot >= n):
            if n is not None and int(robot) == robot:
                raise InputError(f"no robot M{int(robot) + 1} (M1–M{n}; index {int(robot)}, 0-based)")
            raise InputError(
                f"robot must be a mobile-robot index in [0, {n if n is not None else '?'}), got {robot!r}"
            )
        return int(robot)

    def _check_kappa(self, kappa: Sequence[int]) -> list[int]:
        try:
            order = [int(g) for g in kappa]
        except (TypeError, ValueError):
            raise InputError(f"kappa must be a list of group indices, got {kappa!r}") from None
        n = None if self.ctx is None else self.ctx.n_groups
        if (
            not order
            or len(set(order)) != len(order)
            or any(g < 0 or (n is not None and g >= n) for g in order)
        ):
            raise InputError(
                f"kappa must list distinct group indices in [0, {n if n is not None else '?'}), got {kappa!r}"
            )
        return order
