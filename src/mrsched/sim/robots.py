"""The robots phase: each mobile robot's state machine (docs/design.md §2), and the transitions other phases use.

idle/returning → to_pickup (a task in its queue) → loading (at its loading cell) → holding (asks its drop
point for a bay cell) → to_drop (granted) → in_bay (arrived; waits for the fixed-base robot) → serving (the
drop phase, sim/serve.py) → the next task or home. A broken robot does nothing; its loading waits.
"""

from __future__ import annotations

import numpy as np

from mrsched.scheduling.base import WaitingRobot
from mrsched.sim.state import DropPoints, Fleet, TaskBook
from mrsched.sim.stations import Stations
from mrsched.sim.view import RobotState
from mrsched.world.execution import ExecutionModel
from mrsched.world.scenario import Scenario

IDLE, RETURN, TO_PICKUP, LOADING = RobotState.IDLE, RobotState.RETURNING, RobotState.TO_PICKUP, RobotState.LOADING
HOLD, TO_DROP, IN_BAY = RobotState.HOLDING, RobotState.TO_DROP, RobotState.IN_BAY


class Transitions:
    """Moves robots through their states; ``update(t)`` is the robots phase of a step."""

    def __init__(self, sc: Scenario, fleet: Fleet, drops: DropPoints, book: TaskBook, stations: Stations | None,
                 rng_exec: np.random.Generator) -> None:
        self.sc, self.fleet, self.drops, self.book, self.stations = sc, fleet, drops, book, stations
        self.execution: ExecutionModel = sc.execution
        self.rng_exec = rng_exec

    def start_next(self, r: int, t: int) -> None:
        """Begin the next allocated task, or drive home when the queue is empty."""
        fl = self.fleet
        if fl.queue[r]:
            k = fl.queue[r].popleft()
            fl.cur_task[r] = k
            self.book.records[k].start_s = float(t)
            fl.state[r] = TO_PICKUP
            fl.set_goal(r, fl.load_cell[r] if self.stations is None else self.stations.loading_goal(r))
        else:
            fl.cur_task[r] = -1
            fl.state[r] = RETURN
            fl.set_goal(r, fl.parking[r])

    def request_bay(self, r: int, t: int) -> None:
        """A loaded robot asks for a cell in its drop point's bay; it holds where it is until one is granted."""
        fl = self.fleet
        j = self.book.tasks[fl.cur_task[r]].drop
        fl.state[r] = HOLD
        self.drops.bay_requests[j].append(r)
        self.grant_bays(j, t)
        if self.stations is not None and fl.state[r] == HOLD:
            self.stations.hold(r, j)  # to a queue cell, with hold = "queue"

    def grant_bays(self, j: int, t: int) -> None:
        """Free bay cells of drop point ``j`` go to the holding robots first come, first served."""
        fl = self.fleet
        free, req = self.drops.bay_free[j], self.drops.bay_requests[j]
        while free and req:
            r = req.popleft()
            fl.slot[r] = free.pop(0)
            self.book.records[fl.cur_task[r]].bay_granted_s = float(t)
            fl.state[r] = TO_DROP
            fl.set_goal(r, fl.slot[r])
            if self.stations is not None:
                self.stations.granted(r, j)

    def free_bay_cell(self, r: int, j: int) -> None:
        """Robot ``r`` leaves its bay cell of drop point ``j``: the cell is free again (``grant_bays`` hands it on)."""
        fl, drops = self.fleet, self.drops
        drops.bay_free[j].append(fl.slot[r])
        drops.bay_free[j].sort()
        fl.slot[r] = -1

    def update(self, t: int) -> None:
        """The robots phase: start tasks, arrive, load, ask for a bay cell, enter the bay."""
        fl, recs, stations = self.fleet, self.book.records, self.stations
        for r in range(fl.n):
            st = fl.state[r]
            if fl.broken[r]:  # a broken robot does nothing; its loading waits for the repair
                if st == LOADING:
                    fl.timer[r] += 1
                continue
            if st in (IDLE, RETURN):
                if fl.queue[r]:
                    self.start_next(r, t)
                    st = fl.state[r]
                elif st == RETURN and fl.pos[r] == fl.goal[r]:
                    fl.state[r] = IDLE
                    continue
            if st == TO_PICKUP and fl.pos[r] == fl.goal[r] and (stations is None or stations.at_loading_cell(r)):
                recs[fl.cur_task[r]].pickup_arrival_s = float(t)
                fl.state[r] = LOADING
                fl.timer[r] = t + self.execution.load_time.draw(self.sc.load_time_s, self.rng_exec)
                st = LOADING
            if st == LOADING and t >= fl.timer[r]:
                recs[fl.cur_task[r]].loaded_s = float(t)
                self.request_bay(r, t)
                st = fl.state[r]
            if st == TO_DROP and fl.pos[r] == fl.goal[r]:
                k = fl.cur_task[r]
                recs[k].drop_arrival_s = float(t)
                fl.state[r] = IN_BAY
                self.drops.waiting[self.book.tasks[k].drop].append(
                    WaitingRobot(robot=r, group=fl.group[r], arrival_s=float(t), task=k))
