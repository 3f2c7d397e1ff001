"""LoRR 2024 task rules: the revealed pool, schedule proposals, errands reached in order, events.

The start kit's order within a step, kept here: the proposed schedule is validated and applied (all of it or
none), robots' new positions finish errands (a task counts when its last errand is reached), then the pool is
refilled to ``int(numTasksReveal × teamSize)`` open tasks, task ``k`` taking line ``k mod m`` of the tasks file.
A proposal is refused when it gives a robot a task that is not open, gives one task to two robots, or moves a
robot off a task it has opened (reached its first errand).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mrsched.lorr.problem import Problem


@dataclass
class OpenTask:
    id: int
    errands: tuple[int, ...]  # cells
    revealed: int  # timestep
    next_errand: int = 0  # index of the next errand to reach
    robot: int = -1


@dataclass
class TaskPool:
    problem: Problem
    open: dict[int, OpenTask] = field(default_factory=dict)
    revealed: list[tuple[int, int]] = field(default_factory=list)  # (task id, timestep) in reveal order
    next_id: int = 0
    finished: int = 0
    events: list[tuple[int, int, int, int]] = field(default_factory=list)  # (t, robot, task, errands finished)
    schedule_errors: list[tuple[int, int, int, int, str]] = field(default_factory=list)  # (task, a, b, t, what)
    assignment: np.ndarray = None  # type: ignore[assignment]  # task of each robot, -1 if none
    actual_schedule: list[list[tuple[int, int]]] = None  # type: ignore[assignment]
    planner_schedule: list[list[tuple[int, int]]] = None  # type: ignore[assignment]
    new_tasks: list[int] = field(default_factory=list)  # revealed in the last update

    def __post_init__(self) -> None:
        n = self.problem.team_size
        if self.assignment is None:
            self.assignment = np.full(n, -1, dtype=np.int64)
        self.actual_schedule = [[] for _ in range(n)]
        self.planner_schedule = [[] for _ in range(n)]

    def reveal(self, t: int) -> None:
        self.new_tasks = []
        while len(self.open) < self.problem.pool_size:
            k = self.next_id
            self.open[k] = OpenTask(k, self.problem.errands(k), t)
            self.revealed.append((k, t))
            self.new_tasks.append(k)
            self.next_id += 1

    def refusal(self, proposal: np.ndarray) -> tuple[int, int, int, str] | None:
        """Why the kit would refuse ``proposal`` as (task, robot, other robot, reason), or None if it is valid."""
        if proposal.shape != self.assignment.shape:
            return (-1, -1, -1, "Invalid schedule size")
        owner: dict[int, int] = {}
        for a, k in enumerate(proposal.tolist()):
            if k != -1 and k not in self.open:
                return (k, a, -1, "task already finished")
            if k != -1 and k in owner:
                return (k, a, owner[k], "task is already assigned by the second agent at the same time")
            cur = int(self.assignment[a])
            if cur != -1 and self.open[cur].next_errand > 0 and k != cur:
                return (k, a, self.open[cur].robot, "task is already opened by the second agent")
            if k != -1:
                owner[k] = a
        return None

    def propose(self, proposal: np.ndarray, t: int) -> bool:
        """Apply a schedule proposal at timestep ``t`` if the rules allow it; record it either way."""
        proposal = np.asarray(proposal, dtype=np.int64)
        for a, k in enumerate(proposal.tolist()):
            ps = self.planner_schedule[a]
            if not ps or ps[-1][1] != k:
                ps.append((t, k))
        why = self.refusal(proposal)
        if why is not None:
            task, a, b, what = why
            self.schedule_errors.append((task, a, b, t, what))
            return False
        for k in self.assignment[self.assignment >= 0].tolist():
            self.open[k].robot = -1
        self.assignment = proposal.copy()
        for a in np.flatnonzero(proposal >= 0).tolist():
            self.open[int(proposal[a])].robot = a
        for a, k in enumerate(self.assignment.tolist()):
            s = self.actual_schedule[a]
            if not s or s[-1][1] != k:
                s.append((t, k))
        return True

    def reach(self, cells: np.ndarray, t: int) -> list[int]:
        """Robots at ``cells`` (one per robot) at timestep ``t`` reach errands; returns the robots set free."""
        freed = []
        for a in np.flatnonzero(self.assignment >= 0).tolist():
            task = self.open[int(self.assignment[a])]
            if int(cells[a]) != task.errands[task.next_errand]:
                continue
            task.next_errand += 1
            if task.next_errand == len(task.errands):
                self.assignment[a] = -1
                del self.open[task.id]
                self.finished += 1
                freed.append(a)
            self.events.append((t, a, task.id, task.next_errand))
        return freed

    def update(self, proposal: np.ndarray, cells: np.ndarray, t: int) -> list[int]:
        """One step's task update after the robots moved to ``cells`` (timestep ``t``): propose, reach, reveal."""
        self.propose(proposal, t)
        freed = self.reach(cells, t)
        self.reveal(t)
        return freed

    def goal_cell(self, robot: int, proposal: np.ndarray | None = None) -> int:
        """The next errand cell of the robot's task under ``proposal`` (default: the current assignment), or -1."""
        k = int((self.assignment if proposal is None else proposal)[robot])
        if k < 0:
            return -1
        task = self.open[k]
        return task.errands[task.next_errand]
