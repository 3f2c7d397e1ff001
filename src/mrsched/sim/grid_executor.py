"""The grid executor (``executor = "grid"``): robots step cell to cell, one cell per second at most.

Each step every robot wants the next cell of its path (a planned wait just advances its index). Faults hold
some robots (the fault gate), the execution model delays a move with probability ``delay_prob``, robust
execution keeps the last joint plan's order of visits to every cell (the action dependency graph,
:mod:`mrsched.sim.adg`), and the move rule (:func:`~mrsched.sim.moves.resolve_moves`) refuses conflicts. A robot
refused ``DEADLOCK_STEPS`` steps in a row is reported stuck: the planning phase re-routes it. The moves are
then applied and checked: no jump, no shared cell, no swap, no robot on a wall.
"""

from __future__ import annotations

from collections.abc import Iterable

from mrsched.sim.adg import DependencyGraph, allowed_moves
from mrsched.sim.errors import SimulationError
from mrsched.sim.executor import ExecutorContext, register_executor
from mrsched.sim.moves import occupancy_problem, resolve_moves

DEADLOCK_STEPS = 3  # a robot blocked this many steps in a row replans around the robots in its way


class GridExecutor:
    """Discrete moves on the grid with robust execution of joint plans (the default executor)."""

    name = "grid"

    def __init__(self, ctx: ExecutorContext) -> None:
        self.ctx = ctx
        self.adg: DependencyGraph | None = None  # robust execution of the last coordinated plan
        self.plan_t = 0

    def planned(self, robots: Iterable[int], t: int, coordinated: bool) -> None:
        if coordinated:
            path = self.ctx.fleet.path
            self.adg = DependencyGraph({r: path[r] for r in robots})
            self.plan_t = t

    def moving_into(self, robots: Iterable[int]) -> dict[int, int]:
        """Grid robots are always in a cell."""
        return {}

    def behind(self, t: int) -> bool:
        """Whether a robot of the last coordinated plan is ``replan_delay_s`` or more behind its schedule."""
        limit = self.ctx.execution.replan_delay_s
        if not limit or self.adg is None:
            return False
        fl = self.ctx.fleet
        late = t - self.plan_t
        return any(late - fl.pidx[r] >= limit for r in self.adg.robots if fl.pidx[r] < len(fl.path[r]) - 1)

    def execute(self, t: int) -> None:
        ctx = self.ctx
        fl, count = ctx.fleet, ctx.count
        n, pos = fl.n, fl.pos
        want = [-1] * n
        for r in range(n):
            i = fl.pidx[r]
            p = fl.path[r]
            if i + 1 < len(p):
                if p[i + 1] != pos[r]:
                    want[r] = p[i + 1]
                else:
                    fl.pidx[r] = i + 1  # a planned wait
        if ctx.gate.active:
            ctx.gate.hold(want, t)
        q = ctx.execution.delay_prob
        if q > 0:  # a move fails with this probability and the robot stays
            rng = ctx.rng
            for r in range(n):
                if want[r] >= 0 and rng.random() < q:
                    want[r] = -1
                    count.delayed_moves += 1
        if self.adg is not None:  # robust execution: keep the plan's order of visits to every cell
            ok = allowed_moves(self.adg, want, fl.pidx)
            for r in range(n):
                if want[r] >= 0 and not ok[r]:
                    want[r] = -1
                    count.adg_waits += 1
        out = resolve_moves(want, fl.occ)
        for r in out.refused:
            self._refuse(r)
        self._apply(out.moved, want, t)
        self._check(t)

    def _apply(self, moved: tuple[int, ...], want: list[int], t: int) -> None:
        """Execute the granted moves, checking that none jumps, shares a cell or swaps."""
        grid, fl = self.ctx.grid, self.ctx.fleet
        pos, occ = fl.pos, fl.occ
        src = {r: pos[r] for r in moved}
        for r in moved:
            if occ[pos[r]] == r:
                occ[pos[r]] = -1
        for r in moved:
            c = want[r]
            if c not in grid.neighbors[pos[r]]:
                raise SimulationError(f"t={t}: robot {r} would jump from {grid.xy(pos[r])} to {grid.xy(c)}")
            if occ[c] >= 0:
                raise SimulationError(f"t={t}: robots {occ[c]} and {r} in one cell {grid.xy(c)}")
            occ[c] = r
            pos[r] = c
            fl.pidx[r] += 1
            fl.blocked[r] = 0
            if fl.slow_every[r] > 1:
                fl.next_move_t[r] = t + fl.slow_every[r]
        self.ctx.count.moves += len(moved)
        if len(moved) > 1:
            edges = {(src[r], want[r]) for r in moved}
            for r in moved:
                if (want[r], src[r]) in edges:
                    raise SimulationError(f"t={t}: robot {r} swapped cells with another robot")

    def _refuse(self, r: int) -> None:
        fl = self.ctx.fleet
        self.ctx.count.blocked_moves += 1
        fl.blocked[r] += 1
        if fl.blocked[r] >= DEADLOCK_STEPS:
            fl.blocked[r] = 0
            fl.stuck.add(r)

    def _check(self, t: int) -> None:
        """No two robots share a cell, none stands on a wall, and the occupancy table agrees (every step)."""
        fl = self.ctx.fleet
        problem = occupancy_problem(fl.pos, fl.occ, self.ctx.grid.free)
        if problem is not None:
            if "share" in problem:
                self.ctx.count.collisions += 1
            raise SimulationError(f"t={t}: {problem}")


register_executor("grid", GridExecutor)
