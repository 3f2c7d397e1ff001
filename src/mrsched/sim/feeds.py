"""What an allocator or a scheduler that looks ahead learns of the run (docs/design.md §4–5).

Read from the kernel's fleet and drop points and grid distances only, at the moment they are asked: the load
at a drop point (for the demand-aware auction) and the robots on their way to it with a bay cell granted (for
``darts:lookahead``). Expected arrival times are the remaining grid distance at one cell per second.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from mrsched.planning.distances import point_distance
from mrsched.scheduling.base import Scheduler, WaitingRobot
from mrsched.sim.allocate import Distances
from mrsched.sim.state import DropPoints, Fleet, TaskBook
from mrsched.sim.view import RobotState
from mrsched.tasks.allocation import ALLOCATORS, Allocator, DropLoad, check_allocator
from mrsched.world.scenario import Scenario

_CARRYING = (RobotState.TO_PICKUP, RobotState.LOADING, RobotState.HOLDING, RobotState.TO_DROP)
Clock = Callable[[], int]


def _drop_of(fleet: Fleet, book: TaskBook, r: int) -> int:
    k = fleet.cur_task[r]
    return book.tasks[k].drop if k >= 0 else -1


def expected_arrivals(sc: Scenario, fleet: Fleet, book: TaskBook,
                      clock: Clock) -> Callable[[int], Sequence[WaitingRobot]]:
    """``incoming(drop)``: robots driving to a granted bay cell of ``drop``, ``arrival_s`` = expected arrival.

    Robots still loading or holding for a bay cell are left out: the bay may be full, and idling for a robot
    that can only come once someone is served would stall the drop point.
    """
    grid = sc.grid

    def incoming(drop: int) -> list[WaitingRobot]:
        t = clock()
        out = []
        for r in range(fleet.n):
            if fleet.state[r] == RobotState.TO_DROP and _drop_of(fleet, book, r) == drop:
                eta = t + int(grid.dist(fleet.goal[r])[fleet.pos[r]])
                out.append(WaitingRobot(robot=r, group=fleet.group[r], arrival_s=float(eta), task=fleet.cur_task[r]))
        return out

    return incoming


def drop_loads(sc: Scenario, fleet: Fleet, drops: DropPoints, book: TaskBook,
               clock: Clock) -> Callable[[int], DropLoad]:
    """``load(drop)``: the current transfer's end and every robot in the bay or carrying its current task there."""
    grid = sc.grid

    def load(drop: int) -> DropLoad:
        t = clock()
        free_at = float(t) if drops.serving[drop] < 0 else max(float(t), float(drops.serve_end[drop]))
        queue = [(w.group, float(w.arrival_s)) for w in drops.waiting[drop]]
        anchor = grid.dist(sc.drops[drop].bay[0])
        for r in range(fleet.n):
            st = fleet.state[r]
            if st not in _CARRYING or _drop_of(fleet, book, r) != drop:
                continue
            cell, goal = fleet.pos[r], fleet.goal[r]
            if st == RobotState.TO_PICKUP:  # its goal is its own loading cell: one search, not a table per robot
                eta = point_distance(grid, cell, goal) + sc.load_time_s + int(anchor[goal])
            elif st == RobotState.TO_DROP:
                eta = int(grid.dist(goal)[cell])
            else:  # loading or holding at its loading cell
                eta = (sc.load_time_s if st == RobotState.LOADING else 0) + int(anchor[cell])
            queue.append((fleet.group[r], float(t + eta)))
        return DropLoad(free_at_s=free_at, queue=tuple(queue))

    return load


def make_allocator(name: str, sc: Scenario, dist: Distances, scheduler: Scheduler,
                   load: Callable[[int], DropLoad]) -> Allocator:
    """The allocator called ``name``: ``auction`` (default) or ``demand`` (fed ``load`` and the scheduler's κ)."""
    key = check_allocator(name)
    if key == "auction":
        return ALLOCATORS[key](dist.travel, sc.load_time_s, sc.service_time_s)

    def kappa(drop: int) -> list[int] | None:
        snap = scheduler.snapshot()
        if "kappa_by_drop" in snap:
            return [int(g) for g in snap["kappa_by_drop"][drop]]
        return [int(g) for g in snap["kappa"]] if "kappa" in snap else None

    return ALLOCATORS[key](dist.travel, sc.load_time_s, sc.service_time_s, n_groups=len(sc.groups),
                           drop_load=load, kappa=kappa)
