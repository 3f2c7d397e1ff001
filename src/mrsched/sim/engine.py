"""The warehouse simulator: 1 s steps, robots, fixed-base robots at the drop points, invariants (docs/design.md §2).

Data flows one way each step: new tasks → auction → robot state updates → drop-point scheduling → planning
→ move execution → invariant check. Robots keep their state in flat per-robot lists (ints for cells) so the
step loop stays lean; per-task timestamps go into ``TaskRecord``s.

Over 600 lines, and kept in one module on purpose: the step's phases share those per-robot lists, and splitting
them across modules would pass a dozen lists around. What faults do lives apart (``sim/disruption.py``), as do the
move rule (``sim/moves.py``), robust execution (``sim/adg.py``), the fault book (``sim/faults.py``) and the read
model (``sim/view.py``).
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from mrsched.planning import make_planner
from mrsched.planning.lifelong import LifelongPlanner, PlanRequest
from mrsched.scheduling import make_scheduler
from mrsched.scheduling.base import Scheduler, SchedulerContext, WaitingRobot
from mrsched.sim.adg import DependencyGraph, allowed_moves
from mrsched.sim.config import SimConfig, extra_streams, run_streams
from mrsched.sim.disruption import Disruptions
from mrsched.sim.errors import SimulationError
from mrsched.sim.feeds import expected_arrivals, make_allocator
from mrsched.sim.metrics import RunInfo, RunResult, summarize
from mrsched.sim.moves import occupancy_problem, resolve_moves
from mrsched.sim.stations import Stations
from mrsched.sim.view import (
    DropView,
    RobotState,
    RobotView,
    RunCounters,
    SimView,
    Tally,
    TransferView,
    WaitingView,
    freeze_counters,
)
from mrsched.tasks.allocation import Bidder
from mrsched.tasks.stream import generate_tasks, true_pickup_probability
from mrsched.types import Deadline, Status, Task, TaskRecord
from mrsched.world.builtin import load_scenario
from mrsched.world.scenario import Scenario

log = logging.getLogger(__name__)

IDLE, RETURN, TO_PICKUP, LOADING = RobotState.IDLE, RobotState.RETURNING, RobotState.TO_PICKUP, RobotState.LOADING
HOLD, TO_DROP, IN_BAY, SERVING = RobotState.HOLDING, RobotState.TO_DROP, RobotState.IN_BAY, RobotState.SERVING
DEADLOCK_STEPS = 3  # a robot blocked this many steps in a row replans around the robots in its way


class Simulation(Disruptions):
    """One run of the warehouse; ``step()`` advances one second, ``run()`` until every task is done.

    ``scheduler`` and ``planner`` replace the ones ``cfg`` names; ``wrap_scheduler`` wraps the scheduler built
    from ``cfg`` (the supervisor wraps it in the human-override wrapper). ``view()`` is the public read model.
    """

    def __init__(self, cfg: SimConfig, scheduler: Scheduler | None = None,
                 planner: LifelongPlanner | None = None,
                 wrap_scheduler: Callable[[Scheduler], Scheduler] | None = None) -> None:
        cfg.check()
        self.cfg = cfg
        sc = cfg.scenario if isinstance(cfg.scenario, Scenario) else load_scenario(cfg.scenario)
        self.scenario = sc
        self.grid = g = sc.grid
        rng_tasks, rng_sched, self.rng = run_streams(cfg.seed)
        self.tasks = generate_tasks(sc, cfg.tasks, rng_tasks)
        self.planner = planner or make_planner(cfg.planner, **cfg.planner_options)
        self.scheduler = scheduler or make_scheduler(cfg.scheduler, true_p=sc.p, **cfg.scheduler_options)
        if wrap_scheduler is not None:
            self.scheduler = wrap_scheduler(self.scheduler)

        # Robots, numbered group by group; robot k of group i loads at cell k of P_i and parks at its own cell.
        self.robot_group = sc.robot_groups()
        n = self.n = len(self.robot_group)
        self.parking: list[int] = [c for grp in sc.groups for c in grp.parking]
        rank = [0] * n
        seen = [0] * len(sc.groups)
        for r, gi in enumerate(self.robot_group):
            rank[r], seen[gi] = seen[gi], seen[gi] + 1
        # (shared loading cells, fewer than robots: a robot's nominal cell here, the one it gets in self.stations)
        self.load_cell = [sc.pickups[gi].cells[rank[r] % len(sc.pickups[gi].cells)]
                          for r, gi in enumerate(self.robot_group)]
        self.group_robots = [[r for r in range(n) if self.robot_group[r] == gi] for gi in range(len(sc.groups))]
        self.pos: list[int] = list(self.parking)
        self.goal: list[int] = list(self.parking)
        self.path: list[list[int]] = [[c] for c in self.pos]
        self.pidx = [0] * n  # index of the robot's current cell in its path
        self.state: list[RobotState] = [IDLE] * n
        self.timer = [0] * n
        self.queue: list[deque[int]] = [deque() for _ in range(n)]
        self.cur_task = [-1] * n
        self.slot = [-1] * n  # reserved bay cell
        self.blocked = [0] * n
        self.occ = [-1] * g.size
        for r, c in enumerate(self.pos):
            self.occ[c] = r

        # Drop points.
        nd = len(sc.drops)
        self.bay_free: list[list[int]] = [list(d.bay) for d in sc.drops]
        self.bay_requests: list[deque[int]] = [deque() for _ in range(nd)]  # holding robots, in request order
        self.waiting: list[list[WaitingRobot]] = [[] for _ in range(nd)]
        self.serving = [-1] * nd
        self.serve_start = [0] * nd
        self.serve_end = [0] * nd

        # Nominal figures from grid distances: the drop point's "anchor" is its first bay cell.
        self.anchor = [d.bay[0] for d in sc.drops]
        self._dist_to_load = [g.dist(c) for c in self.load_cell]
        self._dist_to_drop = [g.dist(c) for c in self.anchor]
        cycle = []
        for r, gi in enumerate(self.robot_group):
            home, load = self.parking[r], self.load_cell[r]
            q = sc.drop_table[gi]
            to_drop = sum(q[j] * int(self._dist_to_drop[j][load]) for j in range(nd))
            back = sum(q[j] * int(g.dist(home)[self.anchor[j]]) for j in range(nd))
            cycle.append(float(int(self._dist_to_load[r][home]) + sc.load_time_s + to_drop + sc.service_time_s + back))
        self.backlog = [0] * n
        self.held_tasks: list[Task] = []  # released, held back by the allocator (robot -1): offered again
        self.ctx = SchedulerContext(n_groups=len(sc.groups), n_drops=nd, robot_group=list(self.robot_group),
                                    cycle_time_s=cycle, backlog=self.backlog, incoming=expected_arrivals(self))
        self.scheduler.reset(self.ctx, rng_sched)
        self.auction = make_allocator(cfg.allocator, self)  # docs/design.md §4: auction (default) or demand

        self.records = [
            TaskRecord(id=tk.id, created_s=tk.created_s, pickup=tk.pickup, drop=tk.drop, group=tk.pickup,
                       p_pickup=(p := true_pickup_probability(sc, tk)), p_task=p * sc.drop_table[tk.pickup][tk.drop])
            for tk in self.tasks
        ]
        self.next_task = 0
        self.done = 0
        self.t = 0
        self.estimates: list[dict[str, Any]] = []
        self.count = Tally()
        self.stations = Stations(self) if Stations.needed(self) else None  # station congestion, if configured
        self._changed: set[int] = set()
        self._stuck: set[int] = set()
        last = self.tasks[-1].created_s if self.tasks else 0.0
        self.max_time_s = cfg.max_time_s or int(last + 200 * (len(self.tasks) + 50) + 10_000)

        # The imperfect world (issue 10): off unless the scenario's [execution] and [faults] tables say so. Its
        # draws come from streams of their own, so the task stream and the scheduler's draws never change.
        self.execution = sc.execution
        self._rng_exec, rng_faults = extra_streams(cfg.seed)
        self.init_disruptions(rng_faults)
        # Under delays or faults a coordinated planner may plan incrementally: keep the plans still valid, plan
        # the others (planning/planners.py, replan="auto"); fault-free runs plan as they always did.
        self._incremental = self.planner.incremental(self.execution.delay_prob > 0 or self._may_fault)
        self._adg: DependencyGraph | None = None  # robust execution of the last coordinated plan
        self._plan_t = 0
        self._latency_s = 0.0  # planning time owed, below one step
        self._why: set[str] = set()  # what made the next planner call necessary (faults add theirs)
        self._trigger = "goal"
        self.plan_log: list[dict[str, Any]] | None = None  # set to a list to record every planner call

    # --- auction helpers -----------------------------------------------------------------------------
    def _travel(self, robot: int, cell: int, pickup: int, drop: int) -> tuple[int, int]:
        return int(self._dist_to_load[robot][cell]), int(self._dist_to_drop[drop][self.load_cell[robot]])

    def _bidder(self, r: int) -> Bidder:
        """Estimate when robot ``r`` finishes all its allocated tasks, and where it will be then."""
        sc, t = self.scenario, self.t
        load, service = sc.load_time_s, sc.service_time_s

        def whole_task(cell: int, task: Task) -> int:  # from ``cell``: to P_i, load, to D_j, transfer
            to_pickup, to_drop = self._travel(r, cell, task.pickup, task.drop)
            return to_pickup + load + to_drop + service

        st, cell, free_at = self.state[r], self.pos[r], float(t)
        if st in (TO_PICKUP, LOADING, HOLD, TO_DROP, IN_BAY, SERVING):
            task = self.tasks[self.cur_task[r]]
            if st == TO_PICKUP:
                free_at += whole_task(cell, task)
            elif st in (LOADING, HOLD):
                free_at += max(0, self.timer[r] - t) + self._dist_to_drop[task.drop][self.load_cell[r]] + service
            elif st == TO_DROP:
                free_at += self._dist_to_drop[task.drop][cell] + service
            elif st == IN_BAY:
                free_at += service
            else:
                free_at += max(0, self.serve_end[task.drop] - t)
            cell = self.anchor[task.drop]
        for k in self.queue[r]:
            task = self.tasks[k]
            free_at += whole_task(cell, task)
            cell = self.anchor[task.drop]
        return Bidder(robot=r, group=self.robot_group[r], free_at_s=float(free_at), free_cell=int(cell),
                      load=self.backlog[r])

    # --- robot transitions -----------------------------------------------------------------------------
    def _set_goal(self, r: int, cell: int) -> None:
        if self.goal[r] != cell:
            self.goal[r] = cell
            self._changed.add(r)

    def _start_next(self, r: int) -> None:
        """Begin the next allocated task, or drive home when the queue is empty."""
        if self.queue[r]:
            k = self.queue[r].popleft()
            self.cur_task[r] = k
            self.records[k].start_s = float(self.t)
            self.state[r] = TO_PICKUP
            self._set_goal(r, self.load_cell[r] if self.stations is None else self.stations.loading_goal(r))
        else:
            self.cur_task[r] = -1
            self.state[r] = RETURN
            self._set_goal(r, self.parking[r])

    def _request_bay(self, r: int) -> None:
        """A loaded robot asks for a cell in its drop point's bay; it holds where it is until one is granted."""
        j = self.tasks[self.cur_task[r]].drop
        self.state[r] = HOLD
        self.bay_requests[j].append(r)
        self._grant_bays(j)
        if self.stations is not None and self.state[r] == HOLD:
            self.stations.hold(r, j)  # to a queue cell, with hold = "queue"

    def _grant_bays(self, j: int) -> None:
        """Free bay cells of drop point ``j`` go to the holding robots first come, first served."""
        free, req = self.bay_free[j], self.bay_requests[j]
        while free and req:
            r = req.popleft()
            self.slot[r] = free.pop(0)
            self.records[self.cur_task[r]].bay_granted_s = float(self.t)
            self.state[r] = TO_DROP
            self._set_goal(r, self.slot[r])
            if self.stations is not None:
                self.stations.granted(r, j)

    def _release_tasks(self) -> None:
        t = self.t
        held, self.held_tasks = self.held_tasks, []
        for task in held:  # tasks held back earlier go first, in release order
            self._allocate(task, t)
        while self.next_task < len(self.tasks) and self.tasks[self.next_task].created_s <= t:
            task = self.tasks[self.next_task]
            self.next_task += 1
            shift = self.scenario.shift
            if shift is not None and task.id == shift.after_tasks:
                self.scheduler.on_demand_shift(shift.p)  # only the oracle uses it
            self._allocate(task, t)

    def _allocate(self, task: Task, t: int) -> None:
        """Give a released task to the robot the allocator names; robot -1 holds it (tasks/override.py)."""
        robot, _bid = self.auction.allocate(task, self.bidders(task.pickup), float(t))
        if robot < 0:
            self.held_tasks.append(task)
            return
        rec = self.records[task.id]
        rec.robot, rec.allocated_s = robot, float(t)
        self.queue[robot].append(task.id)
        self.backlog[robot] += 1
        self.scheduler.on_task_allocated(task, self.robot_group[robot], float(t))
        snap = self.scheduler.snapshot()
        if snap:
            self.estimates.append({"t": float(t), "task": task.id, **snap})

    def _update_robots(self) -> None:
        t = self.t
        for r in range(self.n):
            st = self.state[r]
            if self.broken[r]:  # a broken robot does nothing; its loading waits for the repair
                if st == LOADING:
                    self.timer[r] += 1
                continue
            if st in (IDLE, RETURN):
                if self.queue[r]:
                    self._start_next(r)
                    st = self.state[r]
                elif st == RETURN and self.pos[r] == self.goal[r]:
                    self.state[r] = IDLE
                    continue
            if st == TO_PICKUP and self.pos[r] == self.goal[r] and (
                    self.stations is None or self.stations.at_loading_cell(r)):
                self.records[self.cur_task[r]].pickup_arrival_s = float(t)
                self.state[r] = LOADING
                self.timer[r] = t + self.execution.load_time.draw(self.scenario.load_time_s, self._rng_exec)
                st = LOADING
            if st == LOADING and t >= self.timer[r]:
                self.records[self.cur_task[r]].loaded_s = float(t)
                self._request_bay(r)
                st = self.state[r]
            if st == TO_DROP and self.pos[r] == self.goal[r]:
                k = self.cur_task[r]
                self.records[k].drop_arrival_s = float(t)
                self.state[r] = IN_BAY
                self.waiting[self.tasks[k].drop].append(
                    WaitingRobot(robot=r, group=self.robot_group[r], arrival_s=float(t), task=k))

    def _update_drops(self) -> None:
        t = self.t
        for j in range(len(self.waiting)):
            r = self.serving[j]
            if self.drop_down[j]:  # the fixed-base robot is down: its transfer pauses, nobody new is served
                if r >= 0:
                    self.serve_end[j] += 1
                continue
            if r >= 0 and t >= self.serve_end[j]:
                k = self.cur_task[r]
                self.records[k].transfer_end_s = float(t)
                self.done += 1
                self.backlog[r] -= 1
                self.bay_free[j].append(self.slot[r])
                self.bay_free[j].sort()
                self.slot[r] = -1
                self.serving[j] = -1
                self._start_next(r)
                self._grant_bays(j)
            if self.serving[j] < 0 and self.waiting[j]:
                w = self.choose(j)
                if w is None:  # the scheduler idles for a robot on its way (darts:lookahead)
                    continue
                self.waiting[j].remove(w)
                self.serving[j] = w.robot
                self.serve_start[j] = t
                self.serve_end[j] = t + self.execution.transfer_time.draw(self.scenario.service_time_s,
                                                                           self._rng_exec, low=1)
                self.state[w.robot] = SERVING
                self.records[w.task].transfer_start_s = float(t)

    def choose(self, j: int) -> WaitingRobot | None:
        """Ask the scheduler which waiting robot drop point ``j`` serves next (None: idle), and check the answer."""
        w = self.scheduler.choose(j, list(self.waiting[j]), float(self.t))
        if w is not None and w not in self.waiting[j]:
            raise SimulationError(f"scheduler {self.scheduler.name!r} chose robot {getattr(w, 'robot', w)} "
                                  f"which is not waiting at drop point {j + 1}")
        return w

    # --- planning ------------------------------------------------------------------------------------
    def _plan(self) -> None:
        """Replan the moving robots whose goal changed; in ``astar`` mode also re-route deadlocked robots."""
        held = self.held
        moving = [r for r in range(self.n) if self.pos[r] != self.goal[r] and not held(r)]
        moving_set = set(moving)
        joint = force = False
        why, self._why = self._why, set()
        if self._adg is not None and self._behind_plan():  # the fleet is far behind its plan: one joint re-plan
            self._changed |= moving_set
            self.count.delay_replans += 1
            joint = True
            why.add("delay")
        if self._replan_all:  # a fault changed the map or the fleet
            if self._incremental:  # the planner keeps the plans still valid on the new map, re-plans the others
                force = True
            else:  # everyone moving plans again
                self._changed |= moving_set
            self._replan_all = False
        every = self.planner.replan_every
        if every and self.t % every == 0:  # a windowed planner plans only a few steps ahead
            self._changed |= moving_set
        changed, stuck = self._changed & moving_set, self._stuck & moving_set
        self._changed, self._stuck = set(), set()
        if not changed and not stuck and not (force and moving):
            return
        if stuck:
            why.add("stuck")
        self._trigger = ",".join(sorted(why)) or "goal"
        for r in range(self.n):  # robots that arrived or stand still: their path is just their cell
            if r not in moving_set:
                self.path[r], self.pidx[r] = [self.pos[r]], 0
        stationary = frozenset(self.pos[r] for r in range(self.n) if r not in moving_set) | self.cell_blocked
        if self.planner.coordinated:
            changed |= stuck  # a coordinated planner re-plans everyone from where they stand
            stuck = set()
        if changed or force:
            current = {r: self.path[r][self.pidx[r]:] for r in moving if r not in changed}
            self._call_planner(moving, changed, current, stationary, keep_valid=self._incremental and not joint)
        rerouted: set[int] = set()
        self._trigger = "deadlock"
        for r in sorted(stuck - changed):
            # Deadlock recovery: route around every other robot where it stands now. Of two robots blocking
            # each other only the lower id re-routes; the other keeps its path and follows once the cell frees
            # (both re-routing at once can mirror each other forever).
            i = self.pidx[r]
            if i + 1 < len(self.path[r]) and self.occ[self.path[r][i + 1]] in rerouted:
                continue
            rerouted.add(r)
            self.count.deadlock_replans += 1
            others = frozenset(self.pos[o] for o in range(self.n) if o != r) | self.cell_blocked
            self._call_planner([r], {r}, {}, others)
            if len(self.path[r]) == 1:
                self._sidestep(r)

    def _call_planner(self, moving: list[int], changed: set[int], current: dict[int, list[int]],
                      obstacles: frozenset[int], keep_valid: bool = False) -> None:
        req = PlanRequest(grid=self.grid, t=self.t, starts={r: self.pos[r] for r in moving},
                          goals={r: self.goal[r] for r in moving}, changed=set(changed), current=current,
                          obstacles=obstacles,
                          deadline=Deadline(self.cfg.planner_options.get("time_limit_s", 10.0)),
                          keep_valid=keep_valid)
        t0 = time.perf_counter()
        res = self.planner.plan(req)
        c = self.count
        dt = time.perf_counter() - t0
        c.planner_time_s += dt
        # Robots that needed a new route: new goals, and (after a fault) paths the call could not keep.
        replanned = len(changed) if res.planned is None else res.planned
        if self.plan_log is not None:  # per-call instrumentation (Simulator.plan_log; benchmarks/faults_walltime.py)
            self.plan_log.append({"t": self.t, "trigger": self._trigger, "robots": len(moving),
                                  "replanned": replanned, "incremental": keep_valid, "expanded": res.expanded,
                                  "seconds": round(dt, 5), "status": res.status.value, "fallback": res.fallback})
        c.planner_calls += 1
        c.replans += replanned
        if res.fallback:
            c.fallbacks += 1
        c.planner_expansions += res.expanded
        # Planning costs simulated time (an option): the re-planned robots hold still while it is computed.
        # Fractions of a second carry over to the next call, so many small searches add up as one big one would.
        self._latency_s += res.expanded / 1000.0 * self.execution.planning_latency_s_per_kexp
        hold = int(self._latency_s)
        self._latency_s -= hold
        for r, p in res.paths.items():
            if not p or p[0] != self.pos[r]:
                raise SimulationError(f"planner {self.planner.name!r} returned a path for robot {r} that does not "
                                      f"start at its cell {self.grid.xy(self.pos[r])}")
            self.path[r], self.pidx[r] = ([p[0]] * hold + p if hold else p), 0
        if self.planner.coordinated:
            self._adg = DependencyGraph({r: self.path[r] for r in res.paths})
            self._plan_t = self.t
        if res.status != Status.SOLVED:
            for r in res.paths:
                if len(self.path[r]) == 1 and self.pos[r] != self.goal[r]:
                    self._stuck.add(r)  # left waiting (no route, or a fallback): try again next step

    def _behind_plan(self) -> bool:
        """Whether a robot of the last coordinated plan is ``replan_delay_s`` or more behind its schedule."""
        limit = self.execution.replan_delay_s
        if not limit or self._adg is None:
            return False
        late = self.t - self._plan_t
        return any(late - self.pidx[r] >= limit for r in self._adg.robots if self.pidx[r] < len(self.path[r]) - 1)

    def _sidestep(self, r: int) -> None:
        """A boxed-in robot steps to a random free neighbouring cell and re-plans next step."""
        free = [c for c in self.grid.neighbors[self.pos[r]] if self.occ[c] < 0 and c not in self.cell_blocked]
        if free:
            c = free[int(self.rng.integers(len(free)))]
            self.path[r], self.pidx[r] = [self.pos[r], c], 0
        self._changed.add(r)

    # --- execution ------------------------------------------------------------------------------------
    def _move(self) -> None:
        """Move every robot one step along its path; the executor (``resolve_moves``) refuses conflicts."""
        n, pos, occ = self.n, self.pos, self.occ
        want = [-1] * n
        for r in range(n):
            i = self.pidx[r]
            p = self.path[r]
            if i + 1 < len(p):
                if p[i + 1] != pos[r]:
                    want[r] = p[i + 1]
                else:
                    self.pidx[r] = i + 1  # a planned wait
        if self.faulty:
            self.hold_faulted(want)
        if self.execution.delay_prob > 0:  # a move fails with this probability and the robot stays
            rng, q = self._rng_exec, self.execution.delay_prob
            for r in range(n):
                if want[r] >= 0 and rng.random() < q:
                    want[r] = -1
                    self.count.delayed_moves += 1
        if self._adg is not None:  # robust execution: keep the plan's order of visits to every cell
            ok = allowed_moves(self._adg, want, self.pidx)
            for r in range(n):
                if want[r] >= 0 and not ok[r]:
                    want[r] = -1
                    self.count.adg_waits += 1
        out = resolve_moves(want, occ)
        for r in out.refused:
            self._refuse(r)
        self._apply_moves(out.moved, want)

    def _apply_moves(self, moved: tuple[int, ...], want: list[int]) -> None:
        """Execute the granted moves, checking that none jumps, shares a cell or swaps."""
        pos, occ = self.pos, self.occ
        src = {r: pos[r] for r in moved}
        for r in moved:
            if occ[pos[r]] == r:
                occ[pos[r]] = -1
        for r in moved:
            c = want[r]
            if c not in self.grid.neighbors[pos[r]]:
                raise SimulationError(f"t={self.t}: robot {r} would jump from {self.grid.xy(pos[r])} "
                                      f"to {self.grid.xy(c)}")
            if occ[c] >= 0:
                raise SimulationError(f"t={self.t}: robots {occ[c]} and {r} in one cell {self.grid.xy(c)}")
            occ[c] = r
            pos[r] = c
            self.pidx[r] += 1
            self.blocked[r] = 0
            if self.slow_every[r] > 1:
                self._next_move_t[r] = self.t + self.slow_every[r]
        self.count.moves += len(moved)
        if len(moved) > 1:
            edges = {(src[r], want[r]) for r in moved}
            for r in moved:
                if (want[r], src[r]) in edges:
                    raise SimulationError(f"t={self.t}: robot {r} swapped cells with another robot")

    def _refuse(self, r: int) -> None:
        self.count.blocked_moves += 1
        self.blocked[r] += 1
        if self.blocked[r] >= DEADLOCK_STEPS:
            self.blocked[r] = 0
            self._stuck.add(r)

    def check_invariants(self) -> None:
        """No two robots share a cell, none stands on a wall, and the occupancy table agrees (every step)."""
        problem = occupancy_problem(self.pos, self.occ, self.grid.free)
        if problem is not None:
            if "share" in problem:
                self.count.collisions += 1
            raise SimulationError(f"t={self.t}: {problem}")

    # --- main loop -----------------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        return self.done == len(self.tasks)

    def step(self) -> bool:
        """Advance one second; returns ``False`` once every task is done."""
        if self.finished:
            return False
        self.apply_faults()
        self._release_tasks()
        self._update_robots()
        self._update_drops()
        if self.finished:
            return False
        self._plan()
        self._move()
        self.check_invariants()
        if self.faulty:
            self.account_faults()
        self.t += 1
        if self.t > self.max_time_s:
            raise SimulationError(f"{len(self.tasks) - self.done} tasks not done after {self.max_time_s} s: "
                                  + "; ".join(f"task {u['task']} {u['reason']}" for u in self.unfinished()))
        return True

    def run(self, progress: Callable[[int, int], None] | None = None) -> RunResult:
        """Step until every task is done; ``progress(done, total)`` is called as tasks complete."""
        wall = time.perf_counter()
        last = -1
        while self.step():
            if progress is not None and self.done != last:
                last = self.done
                progress(self.done, len(self.tasks))
        if progress is not None:
            progress(self.done, len(self.tasks))
        return self.result(wall_s=time.perf_counter() - wall)

    def result(self, wall_s: float = 0.0) -> RunResult:
        """Records and summary of the run so far."""
        overrides = list(self.scheduler.applied_overrides())
        if hasattr(self.auction, "applied_overrides"):  # hand assignments (tasks/override.py)
            overrides += self.auction.applied_overrides()
        info = RunInfo(seed=self.cfg.seed, planner=self.planner.name, scheduler=self.scheduler.name,
                       scenario=self.scenario.name, sim_time_s=self.t)
        summary = summarize(self.records, self.counters(), info, wall_s)
        summary["overrides"] = len(overrides)
        summary["tasks_lost"] = self.tasks_lost()
        return RunResult(records=list(self.records), summary=summary, estimates=list(self.estimates),
                         overrides=overrides, faults=self.fault_log(), operator=list(self.operator_log))

    # --- the public read model ----------------------------------------------------------------------
    def counters(self) -> RunCounters:
        """The run's counters so far (a frozen copy)."""
        self.count.downtime_s = self.book.downtime_s(self.t)
        return freeze_counters(self.count)

    def _remaining_plan(self, r: int) -> tuple[int, ...]:
        """Robot ``r``'s planned cells from its current cell on (its cell alone when it has no plan ahead)."""
        p, i = self.path[r], self.pidx[r]
        return tuple(p[i:]) if i < len(p) and p[i] == self.pos[r] else (self.pos[r],)

    def view(self) -> SimView:
        """A frozen snapshot of the run: robots, drop points, counters, the scheduler's snapshot."""
        robots = tuple(
            RobotView(id=r, cell=self.pos[r], state=self.state[r], group=self.robot_group[r], task=self.cur_task[r],
                      drop=self.tasks[self.cur_task[r]].drop if self.cur_task[r] >= 0 else -1,
                      queue=tuple(self.queue[r]), goal=self.goal[r], broken=self.broken[r],
                      slow_every=self.slow_every[r], plan=self._remaining_plan(r))
            for r in range(self.n))
        drops = []
        for j, d in enumerate(self.scenario.drops):
            r = self.serving[j]
            serving = None if r < 0 else TransferView(robot=r, task=self.cur_task[r],
                                                      start_s=float(self.serve_start[j]),
                                                      end_s=float(self.serve_end[j]))
            drops.append(DropView(
                id=j, serving=serving, bay=tuple(d.bay), bay_free=tuple(self.bay_free[j]),
                waiting=tuple(WaitingView(robot=w.robot, group=w.group, task=w.task, arrival_s=w.arrival_s)
                              for w in self.waiting[j]),
                holding=tuple(self.bay_requests[j]), down=self.drop_down[j]))
        return SimView(t=self.t, released=self.next_task, done=self.done, total=len(self.tasks), robots=robots,
                       drops=tuple(drops), counters=self.counters(), scheduler=dict(self.scheduler.snapshot()),
                       blocked_cells=tuple(sorted(self.cell_blocked)),
                       held_tasks=tuple(k.id for k in self.held_tasks))


def run(cfg: SimConfig, progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Run one simulation to the end."""
    return Simulation(cfg).run(progress)

