"""The drop phase: each drop point's fixed-base robot ends its transfer and asks the scheduler whom to serve next.

A drop point that is down pauses its transfer (its end moves one second per second down) and serves nobody
new. The scheduler's answer is checked: it must name a robot that is waiting there (or None: idle).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mrsched.scheduling.base import Scheduler, WaitingRobot
from mrsched.sim.errors import SimulationError
from mrsched.sim.robots import Transitions
from mrsched.sim.state import DropPoints, Fleet, TaskBook
from mrsched.sim.view import RobotState
from mrsched.world.scenario import Scenario


class Service:
    """The drop phase of a step (``serve(t)``), with the scheduler it asks."""

    def __init__(self, sc: Scenario, fleet: Fleet, drops: DropPoints, book: TaskBook, scheduler: Scheduler,
                 moves: Transitions, rng_exec: np.random.Generator,
                 refill: Callable[[int], None] | None = None) -> None:
        self.sc, self.fleet, self.drops, self.book = sc, fleet, drops, book
        self.scheduler = scheduler
        self.refill = refill  # the closed workload's release (sim/allocate.py), called as each task is done
        self.moves = moves
        self.rng_exec = rng_exec

    def serve(self, t: int) -> None:
        fl, drops, book = self.fleet, self.drops, self.book
        transfer = self.sc.execution.transfer_time
        for j in range(drops.n):
            r = drops.serving[j]
            if drops.down[j]:  # the fixed-base robot is down: its transfer pauses, nobody new is served
                if r >= 0:
                    drops.serve_end[j] += 1
                continue
            if r >= 0 and t >= drops.serve_end[j]:
                k = fl.cur_task[r]
                book.records[k].transfer_end_s = float(t)
                book.done += 1
                fl.backlog[r] -= 1
                self.moves.free_bay_cell(r, j)
                drops.serving[j] = -1
                if self.refill is not None:  # the next task goes out now: the robot just freed may win it
                    self.refill(t)
                self.moves.start_next(r, t)
                self.moves.grant_bays(j, t)
            if drops.serving[j] < 0 and drops.waiting[j]:
                w = self.choose(j, t)
                if w is None:  # the scheduler idles for a robot on its way (darts:lookahead)
                    continue
                drops.waiting[j].remove(w)
                drops.serving[j] = w.robot
                drops.serve_start[j] = t
                drops.serve_end[j] = t + transfer.draw(self.sc.service_time_s, self.rng_exec, low=1)
                fl.state[w.robot] = RobotState.SERVING
                book.records[w.task].transfer_start_s = float(t)

    def choose(self, j: int, t: int) -> WaitingRobot | None:
        """Ask the scheduler which waiting robot drop point ``j`` serves next (None: idle), and check the answer."""
        waiting = self.drops.waiting[j]
        w = self.scheduler.choose(j, list(waiting), float(t))
        if w is not None and w not in waiting:
            raise SimulationError(f"scheduler {self.scheduler.name!r} chose robot {getattr(w, 'robot', w)} "
                                  f"which is not waiting at drop point {j + 1}")
        return w
