"""The LoRR step loop: schedule, plan, move (or wait all, if the planner's actions break a rule), update tasks.

``LorrRun`` holds the state between steps, so a caller can step it, report progress and write partial output
(every ``save_every_s`` seconds of wall time) while a long run goes on.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mrsched.lorr.assign import make_assigner
from mrsched.lorr.distances import DistanceCache, native_module
from mrsched.lorr.grid import Grid
from mrsched.lorr.output import output_json, write_json_atomic
from mrsched.lorr.pibt import NativeRotationPIBT, RotationPIBT
from mrsched.lorr.problem import Problem
from mrsched.lorr.rules import WAIT, advance, first_violation
from mrsched.lorr.taskpool import TaskPool


def _pibt(grid: Grid, cache: DistanceCache, n_robots: int, seed: int = 0) -> RotationPIBT:
    """The rotation PIBT, native when the extension is built (identical actions), else the Python reference."""
    native = NativeRotationPIBT if native_module() is not None else RotationPIBT
    return native(grid, cache, n_robots, seed=seed)


PLANNERS = {"pibt": _pibt, "pibt-python": RotationPIBT}
TABLE_BUDGET_BYTES = 1_500_000_000  # distance tables: at most this much memory


def cache_capacity(problem: Problem, n_nodes: int) -> int:
    """Room for every open task's first errand and every robot's goal, capped by the memory budget."""
    want = problem.pool_size + 2 * problem.team_size + 64
    return max(64, min(want, TABLE_BUDGET_BYTES // (2 * (n_nodes + 1))))


@dataclass
class StepReport:
    t: int
    finished: int
    wall_s: float


class LorrRun:
    def __init__(self, problem: Problem, *, planner: str = "pibt", assign: str = "greedy", seed: int = 0) -> None:
        from mrsched.errors import InputError

        t0 = time.perf_counter()
        if planner not in PLANNERS:
            raise InputError(f"unknown planner {planner!r}; valid names: {', '.join(PLANNERS)}", where="--planner")
        self.problem = problem
        self.grid = Grid.of(problem)
        self.cache = DistanceCache(self.grid, cache_capacity(problem, self.grid.n_nodes))
        self.assigner = make_assigner(assign, self.grid, self.cache)
        self.planner = PLANNERS[planner](self.grid, self.cache, problem.team_size, seed=seed)
        self.pool = TaskPool(problem)
        self.nodes = self.grid.nodes(problem.starts).astype(np.int64)
        self.headings = np.zeros(problem.team_size, dtype=np.int8)  # everyone starts facing east
        self.t = 0
        self.actions: list[np.ndarray] = []
        self.planned: list[np.ndarray] = []
        self.times: list[float] = []
        self.errors: list[list] = []
        self.busy = np.zeros(problem.team_size, dtype=np.int64)
        self.pool.reveal(0)
        self.setup_s = time.perf_counter() - t0

    def goals(self, proposal: np.ndarray) -> np.ndarray:
        cells = self.pool.goal_cells(proposal)
        return np.where(cells >= 0, self.grid.node_of[np.maximum(cells, 0)], -1).astype(np.int64)

    def step(self) -> None:
        t0 = time.perf_counter()
        proposal = self.assigner.propose(self.pool, self.nodes, self.t)
        goals = self.goals(proposal)
        actions = self.planner.plan(self.nodes, self.headings, goals).astype(np.int8)
        elapsed = time.perf_counter() - t0
        nxt, heads = advance(self.grid.nbr, self.nodes, self.headings, actions)
        bad = first_violation(self.nodes, nxt, self.grid.n_nodes)
        self.planned.append(actions)
        if bad is not None:  # the kit's rule: an invalid step becomes a wait for every robot
            self.errors.append([bad.robot, bad.other, self.t + 1, bad.kind])
            actions = np.full_like(actions, WAIT)
            nxt, heads = self.nodes, self.headings
        self.actions.append(actions)
        self.times.append(elapsed)
        self.busy += goals >= 0
        self.nodes, self.headings = nxt, heads
        self.t += 1
        self.pool.update(proposal, self.grid.cell_of[self.nodes], self.t)

    def output(self) -> dict:
        return output_json(self.problem, self.pool, self.actions, self.planned, self.times, self.errors, self.busy)

    def run(self, steps: int, out: Path | None = None, *, save_every_s: float = 30.0,
            on_step: Callable[[StepReport], None] | None = None) -> dict:
        """Run ``steps`` steps; write the output so far to ``out`` every ``save_every_s`` seconds and at the end."""
        start = last_save = time.perf_counter()
        for _ in range(steps):
            self.step()
            now = time.perf_counter()
            if on_step is not None:
                on_step(StepReport(self.t, self.pool.finished, now - start))
            if out is not None and now - last_save >= save_every_s:
                write_json_atomic(out, self.output())
                last_save = time.perf_counter()
        result = self.output()
        if out is not None:
            write_json_atomic(out, result)
        return result
