"""Congestion at the stations (docs/design.md §1): shared loading cells and drop-point queue cells.

Two scenario options the simulator honours through this helper; without them it is never built and the
simulator behaves exactly as before:

- A pickup point with fewer loading cells than its group has robots: the cells are shared. A robot that starts
  a task takes a free loading cell, or waits for one at its parking cell, first come first served per pickup
  point; a cell is handed on the moment its robot leaves for the drop point (or for a queue cell).
- ``hold = "queue"``: a loaded robot whose drop point's bay is full drives to one of the drop point's queue
  cells (in the aisle) and waits there instead of on its loading cell. Bay cells still go to the robots in
  the order they asked; queue cells too. With every queue cell taken the robot holds at its loading cell, as
  by default. Waiting happens only at parking, loading and queue cells, which the scenario generator keeps off
  the aisles' only ways through, so the queues do not block the traffic around them.
  With ``move_up`` (the kinematic model, whose queues stand physically in the aisle) the queue is a line: its
  robots stand in the drop point's queue cells in the order they came, the first listed cell at its head, and
  when one leaves for the bay everyone behind it moves up a cell; the earliest requester still holding at its
  pickup joins at the back.
"""

from __future__ import annotations

from collections import deque

from mrsched.sim.state import DropPoints, Fleet
from mrsched.world.scenario import Scenario


class Stations:
    """Shared loading cells and drop-point queue cells of one run."""

    def __init__(self, sc: Scenario, fleet: Fleet, drops: DropPoints, move_up: bool = False) -> None:
        self.fleet = fleet
        self.drops = drops
        self.pooled = [len(pk.cells) < grp.size for pk, grp in zip(sc.pickups, sc.groups, strict=True)]
        self.free_cells = [list(pk.cells) if pooled else [] for pk, pooled in zip(sc.pickups, self.pooled,
                                                                                    strict=True)]
        self.cell_wait: list[deque[int]] = [deque() for _ in sc.pickups]
        self.cell_of = [-1] * fleet.n  # the shared loading cell a robot holds
        self.queue_mode = sc.hold == "queue"
        self.move_up = move_up
        # Without move_up, each drop point's free queue cells (taken lowest first); with it, the queue cells head
        # first and the line of queued robots, head first (robot line[i] stands in queue_cells[i]).
        self.queue_free = [] if move_up else [list(d.queue) for d in sc.drops]
        self.queue_cells = [list(d.queue) for d in sc.drops] if move_up else []
        self.line: list[list[int]] = [[] for _ in sc.drops] if move_up else []
        self.queue_of = [-1] * fleet.n
        self.moved_up = 0  # times a queued robot moved up a cell
        self.waits_for_cell = 0  # times a robot had to wait for a loading cell
        self.queued = 0  # times a robot went to a queue cell

    @staticmethod
    def needed(sc: Scenario) -> bool:
        return sc.hold == "queue" or any(len(pk.cells) < g.size for pk, g in zip(sc.pickups, sc.groups,
                                                                                   strict=True))

    def loading_goal(self, r: int) -> int:
        """Where robot ``r`` drives when it starts a task: its loading cell, or its parking to wait for one."""
        fleet = self.fleet
        gi = fleet.group[r]
        if not self.pooled[gi]:
            return fleet.load_cell[r]
        if self.cell_of[r] >= 0:
            return self.cell_of[r]
        if self.free_cells[gi]:
            self.cell_of[r] = c = self.free_cells[gi].pop(0)
            fleet.load_cell[r] = c
            return c
        self.cell_wait[gi].append(r)
        self.waits_for_cell += 1
        return fleet.parking[r]

    def at_loading_cell(self, r: int) -> bool:
        """Whether robot ``r`` (driving to its pickup point) has a loading cell, i.e. is not waiting for one."""
        return not self.pooled[self.fleet.group[r]] or self.cell_of[r] >= 0

    def left_pickup(self, r: int) -> None:
        """Robot ``r`` leaves its loading cell: hand the cell to the first robot waiting for one."""
        c = self.cell_of[r]
        if c < 0:
            return
        self.cell_of[r] = -1
        fleet = self.fleet
        gi = fleet.group[r]
        if self.cell_wait[gi]:
            nxt = self.cell_wait[gi].popleft()
            self.cell_of[nxt] = c
            fleet.load_cell[nxt] = c
            fleet.set_goal(nxt, c)
        else:
            self.free_cells[gi].append(c)
            self.free_cells[gi].sort()

    def hold(self, r: int, j: int) -> None:
        """Robot ``r`` could not get a bay cell at drop point ``j``: to a queue cell if there is one free."""
        if not self.queue_mode or self.queue_of[r] >= 0:
            return
        if self.move_up:  # the cell behind the last robot in the line
            line = self.line[j]
            if len(line) == len(self.queue_cells[j]):
                return
            self.queue_of[r] = c = self.queue_cells[j][len(line)]
            line.append(r)
        elif self.queue_free[j]:
            self.queue_of[r] = c = self.queue_free[j].pop(0)
        else:
            return
        self.queued += 1
        self.fleet.set_goal(r, c)
        self.left_pickup(r)

    def granted(self, r: int, j: int) -> None:
        """Robot ``r`` got a bay cell of drop point ``j``: free its loading cell and its queue cell."""
        self.left_pickup(r)
        c = self.queue_of[r]
        if c < 0:
            return
        self.queue_of[r] = -1
        if self.move_up:
            self._close_up(j, r)
        else:
            self.queue_free[j].append(c)
            self.queue_free[j].sort()
        for o in self.drops.bay_requests[j]:  # the earliest requester still holding at its pickup moves up
            if self.queue_of[o] < 0:
                self.hold(o, j)
                break

    def _close_up(self, j: int, r: int) -> None:
        """Robot ``r`` left drop point ``j``'s line: everyone behind it moves up a cell."""
        line, cells, fleet = self.line[j], self.queue_cells[j], self.fleet
        k = line.index(r)
        del line[k]
        for i in range(k, len(line)):
            o = line[i]
            self.queue_of[o] = cells[i]
            fleet.set_goal(o, cells[i])
            self.moved_up += 1
