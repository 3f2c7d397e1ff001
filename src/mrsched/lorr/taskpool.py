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
        self.target = np.full(n, -1, dtype=np.int64)  # next errand cell of each robot's task, -1 if none
        self._last_planned = np.full(n, -2, dtype=np.int64)  # last entry of each planner_schedule (-2: none)
        self._last_actual = np.full(n, -2, dtype=np.int64)

    def reveal(self, t: int) -> None:
        self.new_tasks = []
        while len(self.open) < self.problem.pool_size:
            k = self.next_id
            self.open[k] = OpenTask(k, self.problem.errands(k), t)
            self.revealed.append((k, t))
            self.new_tasks.append(k)
            self.next_id += 1

    def refusal(self, proposal: np.ndarray) -> tuple[int, int, int, str] | None:
        """Why the kit would refuse ``proposal`` as (task, robot, other robot, reason), or None if it is valid.

        The kit checks robot by robot and stops at the first fault; here each kind of fault is found for all
        robots at once and the lowest robot's is reported (in the kit's order of checks for one robot).
        """
        proposal = np.asarray(proposal, dtype=np.int64)
        if proposal.shape != self.assignment.shape:
            return (-1, -1, -1, "Invalid schedule size")
        n = proposal.size
        given = proposal >= 0
        open_ids = np.fromiter(self.open, dtype=np.int64, count=len(self.open))
        not_open = given & ~np.isin(proposal, open_ids)
        dup = np.zeros(n, dtype=bool)
        first_of: dict[int, int] = {}
        idx = np.flatnonzero(given)
        if idx.size:
            order = idx[np.argsort(proposal[idx], kind="stable")]
            same = np.flatnonzero(proposal[order][1:] == proposal[order][:-1])
            dup[order[same + 1]] = True
        cur = self.assignment
        held = np.flatnonzero(cur >= 0)
        opened = np.zeros(n, dtype=bool)
        if held.size:
            started = np.fromiter((self.open[k].next_errand > 0 for k in cur[held].tolist()), dtype=bool,
                                  count=held.size)
            opened[held[started]] = True
        switch = opened & (proposal != cur)
        bad = np.flatnonzero(not_open | dup | switch)
        if not bad.size:
            return None
        a = int(bad[0])
        k = int(proposal[a])
        if not_open[a]:
            return (k, a, -1, "task already finished")
        if dup[a]:
            first_of = {int(x): int(r) for r, x in zip(idx[::-1].tolist(), proposal[idx[::-1]].tolist(),
                                                          strict=True)}
            return (k, a, first_of[k], "task is already assigned by the second agent at the same time")
        return (k, a, self.open[int(cur[a])].robot, "task is already opened by the second agent")

    def propose(self, proposal: np.ndarray, t: int) -> bool:
        """Apply a schedule proposal at timestep ``t`` if the rules allow it; record it either way."""
        proposal = np.asarray(proposal, dtype=np.int64)
        self._record(self.planner_schedule, self._last_planned, proposal, t)
        why = self.refusal(proposal)
        if why is not None:
            task, a, b, what = why
            self.schedule_errors.append((task, a, b, t, what))
            return False
        changed = np.flatnonzero(proposal != self.assignment)
        for a in changed.tolist():
            old = int(self.assignment[a])
            if old >= 0 and old in self.open and self.open[old].robot == a:
                self.open[old].robot = -1
        for a in changed.tolist():
            k = int(proposal[a])
            if k >= 0:
                task = self.open[k]
                task.robot = a
                self.target[a] = task.errands[task.next_errand]
            else:
                self.target[a] = -1
        self.assignment = proposal.copy()
        self._record(self.actual_schedule, self._last_actual, self.assignment, t)
        return True

    @staticmethod
    def _record(entries: list[list[tuple[int, int]]], last: np.ndarray, now: np.ndarray, t: int) -> None:
        for a in np.flatnonzero(now != last).tolist():
            entries[a].append((t, int(now[a])))
        last[:] = now

    def reach(self, cells: np.ndarray, t: int) -> list[int]:
        """Robots at ``cells`` (one per robot) at timestep ``t`` reach errands; returns the robots set free."""
        freed = []
        for a in np.flatnonzero((self.target >= 0) & (np.asarray(cells) == self.target)).tolist():
            task = self.open[int(self.assignment[a])]
            task.next_errand += 1
            if task.next_errand == len(task.errands):
                self.assignment[a] = -1
                self.target[a] = -1
                del self.open[task.id]
                self.finished += 1
                freed.append(a)
            else:
                self.target[a] = task.errands[task.next_errand]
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

    def goal_cells(self, proposal: np.ndarray) -> np.ndarray:
        """``goal_cell`` of every robot under ``proposal``."""
        goals = self.target.copy()
        for a in np.flatnonzero(proposal != self.assignment).tolist():
            goals[a] = self.goal_cell(a, proposal)
        return goals
