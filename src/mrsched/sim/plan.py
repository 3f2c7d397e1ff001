"""The planning phase: re-plan the moving robots whose goal changed, and re-route the ones found stuck.

A coordinated planner (CBS, ECBS, PIBT…) plans everyone moving from where they stand; after a fault an
incremental one keeps the plans still valid (``keep_valid``). Deadlock recovery re-routes a stuck robot around
every other robot where it stands now, and a boxed-in robot sidesteps to a random free neighbour. Planning may
cost simulated time (``planning_latency_s_per_kexp``): the re-planned robots hold still while it is computed
(whole steps of waiting at the head of the path; an executor with ``hold_planned(robots, t, seconds)``, such
as the kinematic one, is told the exact seconds instead).
"""

from __future__ import annotations

import time
from typing import Any, Protocol

import numpy as np

from mrsched.planning.lifelong import LifelongPlanner, PlanRequest
from mrsched.sim.errors import SimulationError
from mrsched.sim.executor import Executor
from mrsched.sim.state import Fleet, PlanTriggers
from mrsched.sim.view import Tally
from mrsched.types import Deadline, Status
from mrsched.world.execution import ExecutionModel
from mrsched.world.grid import Grid


class Obstacles(Protocol):
    """What the faults tell the planning phase: blocked cells, and whether a robot is held where it is."""

    cell_blocked: frozenset[int]

    def held(self, r: int) -> bool: ...


class Planning:
    """The planning phase of a step (``plan(t)``); ``log`` (a list, or None) records every planner call."""

    def __init__(self, grid: Grid, fleet: Fleet, planner: LifelongPlanner, triggers: PlanTriggers,
                 obstacles: Obstacles, executor: Executor, count: Tally, execution: ExecutionModel,
                 time_limit_s: float, rng: np.random.Generator, incremental: bool) -> None:
        self.grid, self.fleet, self.planner, self.triggers = grid, fleet, planner, triggers
        self.obstacles, self.executor, self.count, self.execution = obstacles, executor, count, execution
        self.time_limit_s = time_limit_s
        self.rng = rng  # the simulator's own stream: sidesteps
        self.incremental = incremental
        self.log: list[dict[str, Any]] | None = None
        self._latency_s = 0.0  # planning time owed, below one step
        self._trigger = "goal"

    def plan(self, t: int) -> None:
        """Replan the moving robots whose goal changed; in ``astar`` mode also re-route deadlocked robots."""
        fl, trig = self.fleet, self.triggers
        held = self.obstacles.held
        n = fl.n
        moving = [r for r in range(n) if fl.pos[r] != fl.goal[r] and not held(r)]
        moving_set = set(moving)
        joint = force = False
        why, trig.why = trig.why, set()
        if self.executor.behind(t):  # the fleet is far behind its plan: one joint re-plan
            fl.changed |= moving_set
            self.count.delay_replans += 1
            joint = True
            why.add("delay")
        if trig.everyone:  # a fault changed the map or the fleet
            if self.incremental:  # the planner keeps the plans still valid on the new map, re-plans the others
                force = True
            else:  # everyone moving plans again
                fl.changed |= moving_set
            trig.everyone = False
        every = self.planner.replan_every
        if every and t % every == 0:  # a windowed planner plans only a few steps ahead
            fl.changed |= moving_set
        changed, stuck = fl.changed & moving_set, fl.stuck & moving_set
        fl.changed, fl.stuck = set(), set()
        if not changed and not stuck and not (force and moving):
            return
        if stuck:
            why.add("stuck")
        self._trigger = ",".join(sorted(why)) or "goal"
        for r in range(n):  # robots that arrived or stand still: their path is just their cell
            if r not in moving_set:
                fl.stand(r)
        blocked = self.obstacles.cell_blocked
        stationary = frozenset(fl.pos[r] for r in range(n) if r not in moving_set) | blocked
        if self.planner.coordinated:
            changed |= stuck  # a coordinated planner re-plans everyone from where they stand
            stuck = set()
        if changed or force:
            current = {r: fl.path[r][fl.pidx[r]:] for r in moving if r not in changed}
            self._call(t, moving, changed, current, stationary, keep_valid=self.incremental and not joint)
        rerouted: set[int] = set()
        self._trigger = "deadlock"
        for r in sorted(stuck - changed):
            # Deadlock recovery: route around every other robot where it stands now. Of two robots blocking
            # each other only the lower id re-routes; the other keeps its path and follows once the cell frees
            # (both re-routing at once can mirror each other forever).
            i = fl.pidx[r]
            if i + 1 < len(fl.path[r]) and fl.occ[fl.path[r][i + 1]] in rerouted:
                continue
            rerouted.add(r)
            self.count.deadlock_replans += 1
            others = frozenset(fl.pos[o] for o in range(n) if o != r) | blocked
            self._call(t, [r], {r}, {}, others)
            if len(fl.path[r]) == 1:
                self._sidestep(r)

    def _call(self, t: int, moving: list[int], changed: set[int], current: dict[int, list[int]],
              obstacles: frozenset[int], keep_valid: bool = False) -> None:
        fl = self.fleet
        req = PlanRequest(grid=self.grid, t=t, starts={r: fl.pos[r] for r in moving},
                          goals={r: fl.goal[r] for r in moving}, changed=set(changed), current=current,
                          obstacles=obstacles, deadline=Deadline(self.time_limit_s), keep_valid=keep_valid,
                          moving_into=self.executor.moving_into(moving))
        t0 = time.perf_counter()
        res = self.planner.plan(req)
        c = self.count
        dt = time.perf_counter() - t0
        c.planner_time_s += dt
        # Robots that needed a new route: new goals, and (after a fault) paths the call could not keep.
        replanned = len(changed) if res.planned is None else res.planned
        if self.log is not None:  # per-call instrumentation (benchmarks/faults_walltime.py)
            self.log.append({"t": t, "trigger": self._trigger, "robots": len(moving),
                             "replanned": replanned, "incremental": keep_valid, "expanded": res.expanded,
                             "seconds": round(dt, 5), "status": res.status.value, "fallback": res.fallback})
        c.planner_calls += 1
        c.replans += replanned
        if res.fallback:
            c.fallbacks += 1
        c.planner_expansions += res.expanded
        # Planning costs simulated time (an option): the re-planned robots hold still while it is computed.
        # Fractions of a second carry over to the next call, so many small searches add up as one big one would.
        latency_s = res.expanded / 1000.0 * self.execution.planning_latency_s_per_kexp
        hold_planned = getattr(self.executor, "hold_planned", None)  # a continuous-time executor holds in seconds
        hold = 0
        if hold_planned is None:  # whole steps: the path starts with the held seconds
            self._latency_s += latency_s
            hold = int(self._latency_s)
            self._latency_s -= hold
        for r, p in res.paths.items():
            if not p or p[0] != fl.pos[r]:
                raise SimulationError(f"planner {self.planner.name!r} returned a path for robot {r} that does not "
                                      f"start at its cell {self.grid.xy(fl.pos[r])}")
            fl.path[r], fl.pidx[r] = ([p[0]] * hold + p if hold else p), 0
        self.executor.planned(res.paths, t, self.planner.coordinated)
        if hold_planned is not None and latency_s > 0:
            hold_planned(res.paths, t, latency_s)
        if res.status != Status.SOLVED:
            for r in res.paths:
                if len(fl.path[r]) == 1 and fl.pos[r] != fl.goal[r]:
                    fl.stuck.add(r)  # left waiting (no route, or a fallback): try again next step

    def _sidestep(self, r: int) -> None:
        """A boxed-in robot steps to a random free neighbouring cell and re-plans next step."""
        fl, blocked = self.fleet, self.obstacles.cell_blocked
        free = [c for c in self.grid.neighbors[fl.pos[r]] if fl.occ[c] < 0 and c not in blocked]
        if free:
            c = free[int(self.rng.integers(len(free)))]
            fl.path[r], fl.pidx[r] = [fl.pos[r], c], 0
        fl.changed.add(r)
