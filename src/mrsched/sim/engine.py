"""The simulation kernel: one warehouse run in 1 s steps (docs/design.md §2; the walk-through: docs/architecture.md).

The kernel owns the run's plain state (:mod:`mrsched.sim.state`: the fleet, the drop points, the task book),
builds the phases that change it and calls them in order every step:

    faults → release & allocate → robots → drops (serve) → plan → execute → fault accounting

Each phase is a small object with narrow inputs in a module of its own (sim/disruption.py, sim/allocate.py,
sim/robots.py, sim/serve.py, sim/plan.py, and the executor: sim/executor.py, sim/grid_executor.py). Observers
(:mod:`mrsched.sim.observe`) watch the steps and the events; :meth:`Simulation.advance` is the one loop that
steps a run. The operator's commands (:mod:`mrsched.sim.operator`) are the kernel's public methods.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from mrsched.planning import make_planner
from mrsched.planning.lifelong import LifelongPlanner
from mrsched.scheduling import make_scheduler
from mrsched.scheduling.base import Scheduler, SchedulerContext
from mrsched.sim import grid_executor as _grid_executor  # noqa: F401 - registers the default executor
from mrsched.sim import kinematic as _kinematic  # noqa: F401 - registers the kinematic executor
from mrsched.sim.allocate import Allocation, Distances
from mrsched.sim.audit import tasks_lost, unfinished
from mrsched.sim.config import SimConfig, extra_streams, run_streams
from mrsched.sim.disruption import Disruptions
from mrsched.sim.errors import SimulationError
from mrsched.sim.executor import Executor, ExecutorContext, check_executor, make_executor
from mrsched.sim.feeds import drop_loads, expected_arrivals, make_allocator
from mrsched.sim.metrics import RunInfo, RunResult, summarize
from mrsched.sim.observe import Observer, Progress
from mrsched.sim.operator import Operator
from mrsched.sim.plan import Planning
from mrsched.sim.robots import Transitions
from mrsched.sim.serve import Service
from mrsched.sim.state import PlanTriggers, TaskBook, build_drops, build_fleet
from mrsched.sim.stations import Stations
from mrsched.sim.view import (
    DropView,
    RobotView,
    RunCounters,
    SimView,
    Tally,
    TransferView,
    WaitingView,
    freeze_counters,
)
from mrsched.tasks.allocation import Allocator
from mrsched.tasks.stream import generate_tasks, true_pickup_probability
from mrsched.types import Task, TaskRecord
from mrsched.world.builtin import load_scenario
from mrsched.world.scenario import Scenario

Obs = TypeVar("Obs", bound=Observer)


class Simulation:
    """One run of the warehouse; ``step()`` advances one second, ``run()`` until every task is done.

    ``scheduler`` and ``planner`` replace the ones ``cfg`` names; ``wrap_scheduler`` and ``wrap_allocator`` wrap
    the scheduler and the allocator built from ``cfg`` (the supervisor wraps both in their override wrappers).
    ``view()`` is the public read model; ``fleet``, ``drops`` and ``book`` are the state the phases share.
    """

    def __init__(self, cfg: SimConfig, scheduler: Scheduler | None = None,
                 planner: LifelongPlanner | None = None,
                 wrap_scheduler: Callable[[Scheduler], Scheduler] | None = None,
                 wrap_allocator: Callable[[Allocator], Allocator] | None = None,
                 observers: Sequence[Observer] = ()) -> None:
        cfg.check()
        self.cfg = cfg
        sc = cfg.scenario if isinstance(cfg.scenario, Scenario) else load_scenario(cfg.scenario)
        self.scenario = sc
        self.grid = g = sc.grid
        rng_tasks, rng_sched, rng_sim = run_streams(cfg.seed)
        tasks = generate_tasks(sc, cfg.tasks, rng_tasks)
        self.planner = planner or make_planner(cfg.planner, **cfg.planner_options)
        sched = scheduler or make_scheduler(cfg.scheduler, true_p=sc.p, **cfg.scheduler_options)
        self.scheduler = sched = wrap_scheduler(sched) if wrap_scheduler is not None else sched
        self.t = 0
        self._observers: tuple[Observer, ...] = ()

        # The state: robots (numbered group by group), drop points, tasks and their records.
        self.fleet = fl = build_fleet(sc)
        self.drops = drops = build_drops(sc)
        self.book = book = TaskBook(tasks=tasks, records=[
            TaskRecord(id=tk.id, created_s=tk.created_s, pickup=tk.pickup, drop=tk.drop, group=tk.pickup,
                       p_pickup=(p := true_pickup_probability(sc, tk)), p_task=p * sc.drop_table[tk.pickup][tk.drop])
            for tk in tasks])
        self.count = Tally()
        triggers = PlanTriggers()

        # Nominal cycle times from grid distances: the drop point's "anchor" is its first bay cell.
        dist = Distances(sc, fl, drops)
        nd = drops.n
        cycle = []
        for r, gi in enumerate(fl.group):
            home, load = fl.parking[r], fl.load_cell[r]
            q = sc.drop_table[gi]
            to_drop = sum(q[j] * int(dist.to_drop[j][load]) for j in range(nd))
            back = sum(q[j] * int(dist.to_drop[j][home]) for j in range(nd))  # anchor → home: moves are symmetric
            cycle.append(float(dist.between(home, load) + sc.load_time_s + to_drop + sc.service_time_s + back))
        clock = self._clock
        ctx = SchedulerContext(n_groups=len(sc.groups), n_drops=nd, robot_group=list(fl.group), cycle_time_s=cycle,
                               backlog=fl.backlog, incoming=expected_arrivals(sc, fl, book, clock))
        sched.reset(ctx, rng_sched)

        # The phases.
        self.allocation = alloc = Allocation(sc, fl, drops, book, dist, sched, self.count)
        allocator = make_allocator(cfg.allocator, sc, dist, sched, drop_loads(sc, fl, drops, book, clock))
        alloc.allocator = wrap_allocator(allocator) if wrap_allocator is not None else allocator
        model = cfg.executor
        if model is None:  # the scenario's [execution] model
            model = check_executor(sc.execution.model, f"{cfg.scenario_name}: execution.model", "model")
        # Station congestion; a queue in the aisle moves up under a model whose robots stand there physically.
        self.stations = Stations(sc, fl, drops, move_up=model != "grid") if Stations.needed(sc) else None
        last = tasks[-1].created_s if tasks else 0.0
        self.max_time_s = cfg.max_time_s or int(last + 200 * (len(tasks) + 50) + 10_000)
        # The imperfect world (issue 10): off unless the scenario's [execution] and [faults] tables say so. Its
        # draws come from streams of their own, so the task stream and the scheduler's draws never change.
        rng_exec, rng_faults = extra_streams(cfg.seed)
        self.moves = Transitions(sc, fl, drops, book, self.stations, rng_exec)
        self.service = Service(sc, fl, drops, book, sched, self.moves, rng_exec,
                               alloc.refill if alloc.closed else None)
        self.faults = Disruptions(sc, fl, drops, book, alloc, self.moves, sched, triggers, self.count, rng_faults,
                                  self._emit)
        self.executor: Executor = make_executor(model, ExecutorContext(
            grid=g, fleet=fl, execution=sc.execution, rng=rng_exec, count=self.count, gate=self.faults))
        # Under delays or faults a coordinated planner may plan incrementally: keep the plans still valid, plan
        # the others (planning/planners.py, replan="auto"); fault-free runs plan as they always did.
        incremental = self.planner.incremental(sc.execution.delay_prob > 0 or self.faults.may_fault)
        self.planning = Planning(g, fl, self.planner, triggers, self.faults, self.executor, self.count,
                                 sc.execution, cfg.planner_options.get("time_limit_s", 10.0), rng_sim, incremental)
        self.operator = Operator(sc, fl, book, self.faults, alloc, sched, clock, self._emit)
        for obs in observers:
            self.add_observer(obs)

    def _clock(self) -> int:
        return self.t

    # --- what other code reads ----------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of mobile robots."""
        return self.fleet.n

    @property
    def tasks(self) -> list[Task]:
        return self.book.tasks

    @property
    def records(self) -> list[TaskRecord]:
        return self.book.records

    @property
    def done(self) -> int:
        return self.book.done

    @property
    def finished(self) -> bool:
        return self.book.finished

    @property
    def allocator(self) -> Allocator:
        """The task allocator (wrapped, if the run was built with ``wrap_allocator``)."""
        assert self.allocation.allocator is not None
        return self.allocation.allocator

    @property
    def plan_log(self) -> list[dict[str, Any]] | None:
        """Set to a list to record every planner call (benchmarks/faults_walltime.py)."""
        return self.planning.log

    @plan_log.setter
    def plan_log(self, log: list[dict[str, Any]] | None) -> None:
        self.planning.log = log

    # --- observers ----------------------------------------------------------------------------------------
    def add_observer(self, obs: Obs) -> Obs:
        """Watch this run with ``obs`` from now on (call between steps); ``obs.attached(self)`` is called."""
        self._observers = (*self._observers, obs)
        obs.attached(self)
        return obs

    def remove_observer(self, obs: Observer) -> None:
        self._observers = tuple(o for o in self._observers if o is not obs)

    def _emit(self, event: dict[str, Any]) -> None:
        for obs in self._observers:
            obs.on_event(self, event)

    # --- the step -----------------------------------------------------------------------------------------
    def step(self) -> bool:
        """Advance one second through the phases; returns ``False`` once every task is done."""
        if self.book.finished:
            return False
        observers = self._observers
        for obs in observers:
            obs.before_step(self)
        t, faults = self.t, self.faults
        faults.apply(t)
        self.allocation.release(t)
        self.moves.update(t)
        self.service.serve(t)
        if self.book.finished:
            for obs in observers:
                obs.after_step(self, False)
            return False
        self.planning.plan(t)
        self.executor.execute(t)
        if faults.active:
            faults.account(t)
        self.t = t + 1
        if self.t > self.max_time_s:
            raise SimulationError(f"{len(self.tasks) - self.done} tasks not done after {self.max_time_s} s: "
                                  + "; ".join(f"task {u['task']} {u['reason']}" for u in self.unfinished()))
        for obs in observers:
            obs.after_step(self, True)
        return True

    def advance(self, steps: int | None = None, stop: Callable[[], bool] | None = None) -> int:
        """The one loop that steps a run: up to ``steps`` steps (None: to the end), checking ``stop()`` before
        each. Returns the number of steps that advanced the clock; ``finished`` tells whether the run ended."""
        done = 0
        while (steps is None or done < steps) and not (stop is not None and stop()):
            if not self.step():
                break
            done += 1
        return done

    def run(self, progress: Callable[[int, int], None] | None = None) -> RunResult:
        """Step until every task is done; ``progress(done, total)`` is called as tasks complete."""
        wall = time.perf_counter()
        watch = None if progress is None else self.add_observer(Progress(progress))
        try:
            self.advance()
        finally:
            if watch is not None:
                self.remove_observer(watch)
        if progress is not None:
            progress(self.done, len(self.tasks))
        return self.result(wall_s=time.perf_counter() - wall)

    # --- operator commands (between two steps; see sim/operator.py) ---------------------------------------
    def inject_fault(self, kind: str, target: Any, on: bool, who: str = "operator") -> dict[str, Any]:
        """Break/repair a robot (``robot``), close/open a drop point (``drop``), block/unblock ``cells``."""
        return self.operator.fault(kind, target, on, who)

    def break_robot(self, robot: int, who: str = "operator") -> dict[str, Any]:
        return self.operator.fault("robot", robot, True, who)

    def repair_robot(self, robot: int, who: str = "operator") -> dict[str, Any]:
        return self.operator.fault("robot", robot, False, who)

    def close_drop(self, drop: int, who: str = "operator") -> dict[str, Any]:
        return self.operator.fault("drop", drop, True, who)

    def open_drop(self, drop: int, who: str = "operator") -> dict[str, Any]:
        return self.operator.fault("drop", drop, False, who)

    def block_cells(self, cells: Sequence[Sequence[int]], who: str = "operator") -> dict[str, Any]:
        return self.operator.fault("cells", cells, True, who)

    def unblock_cells(self, cells: Sequence[Sequence[int]], who: str = "operator") -> dict[str, Any]:
        return self.operator.fault("cells", cells, False, who)

    def move_task(self, task: int, robot: int, who: str = "operator") -> dict[str, Any]:
        """Move queued ``task`` to ``robot`` of the same group (the end of its queue)."""
        return self.operator.move_task(task, robot, who)

    def assign(self, task: int, robot: int, who: str = "operator") -> dict[str, Any]:
        """Give a released task not yet started (held or queued) to ``robot`` of its group (supervised runs)."""
        return self.operator.assign(task, robot, who)

    def hold_arrivals(self, seconds: float, who: str = "operator") -> float:
        """Hold each arriving task for up to ``seconds`` (0: off) before the allocator decides (supervised runs)."""
        return self.operator.hold_arrivals(seconds, who)

    def pin(self, drop: int, robot: int, who: str = "operator") -> None:
        """Serve ``robot`` next at ``drop`` (supervised runs)."""
        self.operator.pin(drop, robot, who)

    def set_order(self, drop: int, kappa: Sequence[int], services: int | None = None,
                  who: str = "operator") -> None:
        """Serve ``drop`` by group order ``kappa`` for ``services`` services (supervised runs)."""
        self.operator.set_order(drop, kappa, services, who)

    def clear_overrides(self, drop: int | None = None, who: str = "operator") -> None:
        """Forget the pins and order of ``drop`` (every drop point if None; supervised runs)."""
        self.operator.clear(drop, who)

    # --- results and the public read model ----------------------------------------------------------------
    def result(self, wall_s: float = 0.0) -> RunResult:
        """Records and summary of the run so far."""
        overrides = list(self.scheduler.applied_overrides())
        if hasattr(self.allocator, "applied_overrides"):  # hand assignments (tasks/override.py)
            overrides += self.allocator.applied_overrides()
        info = RunInfo(seed=self.cfg.seed, planner=self.planner.name, scheduler=self.scheduler.name,
                       scenario=self.scenario.name, sim_time_s=self.t)
        summary = summarize(self.records, self.counters(), info, wall_s)
        summary["overrides"] = len(overrides)
        summary["tasks_lost"] = self.tasks_lost()
        hits = getattr(self.planner, "budget_hits", None)  # searches that ran out of budget (a starved planner)
        if isinstance(hits, int):
            summary["planner_budget_hits"] = hits
        return RunResult(records=list(self.records), summary=summary, estimates=list(self.book.estimates),
                         overrides=overrides, faults=self.fault_log(), operator=list(self.operator.log))

    def counters(self) -> RunCounters:
        """The run's counters so far (a frozen copy)."""
        self.count.downtime_s = self.faults.faults.downtime_s(self.t)
        return freeze_counters(self.count)

    def fault_log(self) -> list[dict[str, Any]] | None:
        """faults.json: every fault that happened (None when the run could have none)."""
        return self.faults.fault_log()

    def tasks_lost(self) -> int:
        """Released tasks neither done nor held by exactly one robot: always 0."""
        return tasks_lost(self.fleet, self.book)

    def unfinished(self) -> list[dict[str, Any]]:
        """Each task not done yet, with where it is and why it is not done."""
        return unfinished(self.fleet, self.drops, self.book, self.faults)

    def view(self) -> SimView:
        """A frozen snapshot of the run: robots, drop points, counters, the scheduler's snapshot."""
        fl, drops, tasks = self.fleet, self.drops, self.book.tasks
        robots = tuple(
            RobotView(id=r, cell=fl.pos[r], state=fl.state[r], group=fl.group[r], task=fl.cur_task[r],
                      drop=tasks[fl.cur_task[r]].drop if fl.cur_task[r] >= 0 else -1,
                      queue=tuple(fl.queue[r]), goal=fl.goal[r], broken=fl.broken[r],
                      slow_every=fl.slow_every[r], plan=fl.remaining_plan(r))
            for r in range(fl.n))
        views = []
        for j, d in enumerate(self.scenario.drops):
            r = drops.serving[j]
            serving = None if r < 0 else TransferView(robot=r, task=fl.cur_task[r],
                                                      start_s=float(drops.serve_start[j]),
                                                      end_s=float(drops.serve_end[j]))
            views.append(DropView(
                id=j, serving=serving, bay=tuple(d.bay), bay_free=tuple(drops.bay_free[j]),
                waiting=tuple(WaitingView(robot=w.robot, group=w.group, task=w.task, arrival_s=w.arrival_s)
                              for w in drops.waiting[j]),
                holding=tuple(drops.bay_requests[j]), down=drops.down[j]))
        return SimView(t=self.t, released=self.book.next_task, done=self.done, total=len(tasks), robots=robots,
                       drops=tuple(views), counters=self.counters(), scheduler=dict(self.scheduler.snapshot()),
                       blocked_cells=tuple(sorted(self.faults.cell_blocked)),
                       held_tasks=tuple(k.id for k in self.book.held))


def run(cfg: SimConfig, progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Run one simulation to the end."""
    return Simulation(cfg).run(progress)
