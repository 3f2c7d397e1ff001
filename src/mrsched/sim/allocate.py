"""The release-and-allocate phase: tasks whose time has come go to the robot the allocator names.

The allocator (docs/design.md §4: the auction or the demand-aware auction, possibly wrapped by the operator's
override) sees each robot as a :class:`~mrsched.tasks.allocation.Bidder`: when it will have finished all its
allocated tasks and where it will stand then, estimated from grid distances.
"""

from __future__ import annotations

from dataclasses import replace

from mrsched.planning.distances import point_distance
from mrsched.scheduling.base import Scheduler
from mrsched.sim.state import DropPoints, Fleet, TaskBook
from mrsched.sim.view import RobotState, Tally
from mrsched.tasks.allocation import Allocator, Bidder
from mrsched.types import Task
from mrsched.world.scenario import Scenario

_BUSY = (RobotState.TO_PICKUP, RobotState.LOADING, RobotState.HOLDING, RobotState.TO_DROP, RobotState.IN_BAY,
         RobotState.SERVING)


class Distances:
    """Grid distances the nominal figures use: to each drop point's anchor (one shared table each) and between a
    robot's cell and its loading cell (exact point-to-point searches, remembered; no table per robot)."""

    MAX_PAIRS = 1 << 20  # remembered point-to-point distances; forgotten all at once beyond this

    def __init__(self, sc: Scenario, fleet: Fleet, drops: DropPoints) -> None:
        g = self.grid = sc.grid
        self.load_cell = fleet.load_cell
        self.to_drop = [g.dist(c) for c in drops.anchor]
        self._anchor = {c: j for j, c in reversed(list(enumerate(drops.anchor)))}
        self._pairs: dict[tuple[int, int], int] = {}

    def between(self, a: int, b: int) -> int:
        """Distance between cells ``a`` and ``b`` (the grid's moves are symmetric): a drop point's table when one
        of them is its anchor, ``b``'s table if the grid holds it already, else a bounded search
        (planning/distances.py), remembered."""
        j = self._anchor.get(a)
        if j is not None:
            return int(self.to_drop[j][b])
        j = self._anchor.get(b)
        if j is not None:
            return int(self.to_drop[j][a])
        table = self.grid.cached_dist(b)  # a goal's table the planner holds already (a robot's loading cell)
        if table is not None:
            return int(table[a])
        key = (a, b) if a < b else (b, a)
        d = self._pairs.get(key)
        if d is None:
            if len(self._pairs) >= self.MAX_PAIRS:
                self._pairs.clear()
            d = self._pairs[key] = point_distance(self.grid, a, b)
        return d

    def travel(self, robot: int, cell: int, pickup: int, drop: int) -> tuple[int, int]:
        """(from ``cell`` to robot's loading cell, from its loading cell to ``drop``), in cells."""
        load = self.load_cell[robot]
        return self.between(cell, load), int(self.to_drop[drop][load])


class Allocation:
    """Releases tasks and allocates each to a robot of its group Ψ; ``allocator`` may be swapped only through
    the kernel's ``wrap_allocator`` hook."""

    def __init__(self, sc: Scenario, fleet: Fleet, drops: DropPoints, book: TaskBook, dist: Distances,
                 scheduler: Scheduler, count: Tally) -> None:
        self.sc, self.fleet, self.drops, self.book, self.dist = sc, fleet, drops, book, dist
        self.scheduler = scheduler
        self.count = count
        self.allocator: Allocator | None = None  # set by the kernel once the allocator is built
        self.closed = sc.arrival == "closed"
        self._bids: dict[int, Bidder] | None = None  # within one release: robots' bidders not changed since

    def _batch(self, release, t: int) -> None:  # type: ignore[no-untyped-def]
        """Run one release with the bidders remembered: only the robot that won a task is estimated again (the
        fleet changes nowhere else while tasks are released, so a burst of n tasks costs no n × group estimates)."""
        self._bids = {}
        try:
            release(t)
        finally:
            self._bids = None

    def release(self, t: int) -> None:
        """Offer the held tasks again, then release the tasks created by ``t`` (closed: ``refill``)."""
        self._batch(self._release, t)

    def _release(self, t: int) -> None:
        book = self.book
        held, book.held = book.held, []
        for task in held:  # tasks held back earlier go first, in release order
            self.allocate(task, t)
        if self.closed:
            self._refill(t)
            return
        while book.next_task < len(book.tasks) and book.tasks[book.next_task].created_s <= t:
            self._release_next(t)

    def refill(self, t: int) -> None:
        """The closed workload: release the next tasks of the stream, stamped ``t``, until as many are in flight
        (released, not done) as the fleet has robots. The drop phase calls it as each task is done."""
        self._batch(self._refill, t)

    def _refill(self, t: int) -> None:
        book, n = self.book, self.fleet.n
        while book.next_task < len(book.tasks) and book.next_task - book.done < n:
            k = book.next_task
            book.tasks[k] = replace(book.tasks[k], created_s=float(t))
            book.records[k].created_s = float(t)
            self._release_next(t)

    def _release_next(self, t: int) -> None:
        book, shift = self.book, self.sc.shift
        task = book.tasks[book.next_task]
        book.next_task += 1
        if shift is not None and task.id == shift.after_tasks:
            self.scheduler.on_demand_shift(shift.p)  # only the oracle uses it
        self.allocate(task, t)

    def allocate(self, task: Task, t: int) -> None:
        """Give a released task to the robot the allocator names; robot -1 holds it (tasks/override.py)."""
        assert self.allocator is not None
        robot, _bid = self.allocator.allocate(task, self.bidders(task.pickup, t), float(t))
        if robot < 0:
            self.book.held.append(task)
            return
        rec = self.book.records[task.id]
        rec.robot, rec.allocated_s = robot, float(t)
        self.fleet.queue[robot].append(task.id)
        self.fleet.backlog[robot] += 1
        if self._bids is not None:
            self._bids.pop(robot, None)
        self.scheduler.on_task_allocated(task, self.fleet.group[robot], float(t))
        snap = self.scheduler.snapshot()
        if snap:
            self.book.estimates.append({"t": float(t), "task": task.id, **snap})

    def reallocate(self, k: int, t: int) -> int:
        """Put task ``k`` (in nobody's queue now) back to auction; returns the robot that wins it."""
        assert self.allocator is not None
        task = self.book.tasks[k]
        robot, _bid = self.allocator.allocate(task, self.bidders(task.pickup, t), float(t))
        rec = self.book.records[k]
        rec.robot = robot
        rec.reallocations += 1
        self.count.reallocations += 1
        self.fleet.queue[robot].append(k)
        self.fleet.backlog[robot] += 1
        return robot

    def bidders(self, group: int, t: int) -> list[Bidder]:
        """The bidders for a task of ``group``: its working robots (all of them if none works)."""
        robots = self.fleet.group_robots[group]
        broken = self.fleet.broken
        working = [r for r in robots if not broken[r]]
        bids = self._bids
        if bids is None:
            return [self.bidder(r, t) for r in (working or robots)]
        out = []
        for r in working or robots:
            b = bids.get(r)
            if b is None:
                b = bids[r] = self.bidder(r, t)
            out.append(b)
        return out

    def bidder(self, r: int, t: int) -> Bidder:
        """Estimate when robot ``r`` finishes all its allocated tasks, and where it will be then."""
        fl, dist, tasks = self.fleet, self.dist, self.book.tasks
        load, service = self.sc.load_time_s, self.sc.service_time_s
        anchor = self.drops.anchor

        def whole_task(cell: int, task: Task) -> int:  # from ``cell``: to P_i, load, to D_j, transfer
            to_pickup, to_drop = dist.travel(r, cell, task.pickup, task.drop)
            return to_pickup + load + to_drop + service

        st, cell, free_at = fl.state[r], fl.pos[r], float(t)
        if st in _BUSY:
            task = tasks[fl.cur_task[r]]
            if st == RobotState.TO_PICKUP:
                free_at += whole_task(cell, task)
            elif st in (RobotState.LOADING, RobotState.HOLDING):
                free_at += max(0, fl.timer[r] - t) + dist.to_drop[task.drop][fl.load_cell[r]] + service
            elif st == RobotState.TO_DROP:
                free_at += dist.to_drop[task.drop][cell] + service
            elif st == RobotState.IN_BAY:
                free_at += service
            else:
                free_at += max(0, self.drops.serve_end[task.drop] - t)
            cell = anchor[task.drop]
        for k in fl.queue[r]:
            task = tasks[k]
            free_at += whole_task(cell, task)
            cell = anchor[task.drop]
        return Bidder(robot=r, group=fl.group[r], free_at_s=float(free_at), free_cell=int(cell), load=fl.backlog[r])
