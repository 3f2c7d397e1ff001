"""The simulation kernel's plain state: the fleet of mobile robots, the drop points and the task book.

Every phase of a step (docs/architecture.md) reads and writes these objects and nothing else of the run. The
fleet keeps its robots in flat per-robot lists (robot ``r`` at index ``r``, ints for cells) so that the hot
loops stay lean; per-task timestamps go into the book's ``TaskRecord``s.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

from mrsched.scheduling.base import WaitingRobot
from mrsched.sim.view import RobotState
from mrsched.types import Task, TaskRecord
from mrsched.world.scenario import Scenario


@dataclass
class Fleet:
    """The mobile robots, numbered group by group; robot ``r`` of group Ψi parks at ``parking[r]``.

    ``path[r][pidx[r]]`` is the robot's cell while it follows its plan. ``changed`` holds the robots whose goal
    changed since the last planning phase, ``stuck`` those the executor found blocked too long: the planning
    phase reads and empties both.
    """

    group: list[int]
    parking: list[int]
    load_cell: list[int]  # its nominal loading cell (a shared one is handed out by sim/stations.py)
    group_robots: list[list[int]]
    pos: list[int]
    goal: list[int]
    path: list[list[int]]
    pidx: list[int]
    state: list[RobotState]
    timer: list[int]  # when its loading ends
    queue: list[deque[int]]  # allocated task ids not started yet
    cur_task: list[int]
    slot: list[int]  # its reserved bay cell (-1: none)
    blocked: list[int]  # steps in a row its move was refused
    occ: list[int]  # robot in each cell (-1: none)
    backlog: list[int]  # tasks allocated and not done (the scheduler's context reads this list)
    broken: list[bool]
    slow_every: list[int]  # moves one cell every this many steps
    next_move_t: list[int]  # a slow robot's next move, at the earliest
    changed: set[int] = field(default_factory=set)
    stuck: set[int] = field(default_factory=set)

    @property
    def n(self) -> int:
        return len(self.group)

    def set_goal(self, r: int, cell: int) -> None:
        """Send robot ``r`` to ``cell``; a new goal is re-planned at the next planning phase."""
        if self.goal[r] != cell:
            self.goal[r] = cell
            self.changed.add(r)

    def stand(self, r: int) -> None:
        """Robot ``r``'s plan becomes its own cell."""
        self.path[r], self.pidx[r] = [self.pos[r]], 0

    def remaining_plan(self, r: int) -> tuple[int, ...]:
        """Robot ``r``'s planned cells from its current cell on (its cell alone when it has no plan ahead)."""
        p, i = self.path[r], self.pidx[r]
        return tuple(p[i:]) if i < len(p) and p[i] == self.pos[r] else (self.pos[r],)


def build_fleet(sc: Scenario) -> Fleet:
    """Every robot parked at its own cell, idle; robot k of group i loads at cell k of P_i (modulo its cells)."""
    group = sc.robot_groups()
    n = len(group)
    parking = [c for grp in sc.groups for c in grp.parking]
    rank = [0] * n
    seen = [0] * len(sc.groups)
    for r, gi in enumerate(group):
        rank[r], seen[gi] = seen[gi], seen[gi] + 1
    load_cell = [sc.pickups[gi].cells[rank[r] % len(sc.pickups[gi].cells)] for r, gi in enumerate(group)]
    occ = [-1] * sc.grid.size
    for r, c in enumerate(parking):
        occ[c] = r
    return Fleet(group=list(group), parking=parking, load_cell=load_cell,
                 group_robots=[[r for r in range(n) if group[r] == gi] for gi in range(len(sc.groups))],
                 pos=list(parking), goal=list(parking), path=[[c] for c in parking], pidx=[0] * n,
                 state=[RobotState.IDLE] * n, timer=[0] * n, queue=[deque() for _ in range(n)],
                 cur_task=[-1] * n, slot=[-1] * n, blocked=[0] * n, occ=occ, backlog=[0] * n,
                 broken=[False] * n, slow_every=[1] * n, next_move_t=[0] * n)


@dataclass
class DropPoints:
    """The drop points D_j: bay cells, the holding robots' requests, the waiting bay, the current transfer."""

    anchor: list[int]  # its first bay cell: where nominal distances end
    bay_free: list[list[int]]
    bay_requests: list[deque[int]]  # holding robots, in request order
    waiting: list[list[WaitingRobot]]
    serving: list[int]  # robot being served (-1: none)
    serve_start: list[int]
    serve_end: list[int]
    down: list[bool]  # its fixed-base robot is down

    @property
    def n(self) -> int:
        return len(self.anchor)


def build_drops(sc: Scenario) -> DropPoints:
    nd = len(sc.drops)
    return DropPoints(anchor=[d.bay[0] for d in sc.drops], bay_free=[list(d.bay) for d in sc.drops],
                      bay_requests=[deque() for _ in range(nd)], waiting=[[] for _ in range(nd)],
                      serving=[-1] * nd, serve_start=[0] * nd, serve_end=[0] * nd, down=[False] * nd)


@dataclass
class TaskBook:
    """The run's tasks (released in order), their records, what is held back, and the scheduler's estimates."""

    tasks: list[Task]
    records: list[TaskRecord]
    next_task: int = 0  # tasks[:next_task] are released
    done: int = 0
    held: list[Task] = field(default_factory=list)  # released, held back by the allocator (robot -1)
    estimates: list[dict[str, Any]] = field(default_factory=list)

    @property
    def finished(self) -> bool:
        return self.done == len(self.tasks)

    def is_held(self, k: int) -> bool:
        return any(task.id == k for task in self.held)


@dataclass
class PlanTriggers:
    """Why the next planning phase must run beyond new goals: ``why`` names causes (faults add theirs),
    ``everyone`` asks for every moving robot (a fault changed the map or the fleet)."""

    why: set[str] = field(default_factory=set)
    everyone: bool = False

    def fault(self, cause: str) -> None:
        self.why.add(cause)
        self.everyone = True
