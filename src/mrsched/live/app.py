"""The live supervisor console's server side (docs/design.md §5, §8; issue 6): a warehouse run on the rosbridge hub.

A :class:`LiveRun` owns one :class:`~mrsched.sim.Simulation` whose drop-point scheduler is wrapped in the
human-override wrapper (:class:`~mrsched.scheduling.override.OverrideScheduler`). Its own thread steps the
simulation paced to the wall clock (``speed`` simulated seconds per wall second; pausable; the speed can change
while it runs) and publishes the state at ``rate_hz`` on the topics below. The hub keeps serving meanwhile:
stepping never happens on the event loop.

Publishing coalesces: the run thread builds one message per topic per tick and hands the latest set to the
loop in a single callback (never more than one callback in flight; newer state replaces older unsent state),
and the state topics are latched, so each client's queue holds at most one copy of each (the hub replaces an
older queued copy of a latched topic). A slow client therefore only ever sees a newer state, never a backlog.

Topics (all under ``prefix``, default ``/mrsched``; all typed: each message follows its ``.msg`` definition in
``mrsched/msgs``, shapes in docs/supervisor.md):

* ``robots`` (``mrsched_msgs/FleetState``) — every mobile robot: id, name, group, x, y, state, task, drop.
* ``robots/poses`` (``geometry_msgs/PoseArray``) — the same robots' poses (frame ``map``, x = column,
  y = row, 1 m cells, yaw along the last move), for ROS clients.
* ``drops`` (``mrsched_msgs/DropState``) — per drop point: waiting bay and queue, the fixed-base robot's
  current transfer and its progress, pending overrides, κ.
* ``scheduler`` (``mrsched_msgs/SchedulerState``) — κ, the bandit's estimates and the true p (``null`` and
  ``hidden: true`` in study mode).
* ``metrics`` (``mrsched_msgs/RunMetrics``) — running metrics, run status (speed, paused, finished), lag and
  the server's outgoing queue depths.
* ``overrides`` (``mrsched_msgs/OverrideLog``) — every command received and every override applied.
* ``map`` (``mrsched_msgs/WarehouseMap``, latched once) and ``map/grid`` (``nav_msgs/OccupancyGrid``).

Services (``prefix`` + name; every one needs the operator ``token``; see :mod:`mrsched.live.services`):
``override/pin``, ``override/set_order``, ``override/clear``, ``pause``, ``resume``, ``set_speed``, ``save``;
``override/assign`` and ``override/hold_arrivals`` hand-assign tasks through the allocation wrapper
(:class:`~mrsched.tasks.override.OverrideAllocator`).
Drop points, robots and groups are 0-based indices in the protocol; the messages also carry the paper's names
(D1, M1, Ψ1). The messages are built from ``Simulation.view()`` by :mod:`mrsched.live.messages`; the pacing is
:class:`~mrsched.sim.realtime.RealtimeRunner`'s.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mrsched.errors import InputError
from mrsched.live import messages
from mrsched.live.rosview.mapping import robot_poses
from mrsched.live.services import SupervisorServices
from mrsched.live.topics import STATE_TOPICS, STATIC_TOPICS, TYPES, check_speed, queue_depths
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import Hub, JsonDict
from mrsched.scheduling.override import OverrideScheduler
from mrsched.sim.config import SimConfig
from mrsched.sim.engine import Simulation
from mrsched.sim.errors import SimulationError
from mrsched.sim.metrics import RunResult, summarize_records, write_run
from mrsched.sim.observe import Observer
from mrsched.sim.realtime import RealtimeRunner
from mrsched.sim.record import run_record, write_run_record
from mrsched.sim.view import SimView
from mrsched.tasks.override import OverrideAllocator

__all__ = ["STATE_TOPICS", "LiveRun", "check_speed", "host_live_run"]

log = logging.getLogger(__name__)


class _Changes(Observer):
    """Publishes at the next tick whenever something happens to the run: an operator command (from any path)
    or a fault that starts or ends."""

    def __init__(self, dirty: threading.Event) -> None:
        self.dirty = dirty

    def on_event(self, sim: Simulation, event: dict[str, Any]) -> None:
        self.dirty.set()


@dataclass
class _Outbox:
    """The latest unsent messages (topic → msg); at most one hand-over to the loop in flight."""

    lock: threading.Lock
    msgs: dict[str, JsonDict]
    scheduled: bool = False


class LiveRun:
    """One warehouse simulation stepped live on its own thread, published on ``hub``, steered by overrides.

    ``cfg`` fixes the run as for ``mrsched run``; ``speed`` is simulated seconds per wall second; ``paused``
    starts it paused; ``run_out`` is where the run is saved (tasks.csv, summary.json, overrides.json,
    commands.json) when it ends or is stopped; ``hide_truth`` (study mode) keeps the true demand off the wire.
    """

    def __init__(
        self,
        hub: Hub,
        cfg: SimConfig,
        guard: TokenGuard,
        *,
        speed: float = 1.0,
        paused: bool = False,
        run_out: Path | None = None,
        rate_hz: float = 10.0,
        hide_truth: bool = False,
        prefix: str = "/mrsched",
        chart_points: int = 600,
    ) -> None:
        if not (0 < rate_hz <= 100):
            raise InputError(f"rate must be in (0, 100] Hz, got {rate_hz!r}")
        self.hub = hub
        self.cfg = cfg
        self.guard = guard
        self.prefix = "/" + prefix.strip("/")
        self.rate_hz = float(rate_hz)
        self.hide_truth = bool(hide_truth)
        self.run_out = None if run_out is None else Path(run_out)
        self.chart_points = chart_points
        self._cond = threading.Condition()
        self._stop = False
        self._thread: threading.Thread | None = None
        self._outbox = _Outbox(threading.Lock(), {})
        self._dirty = threading.Event()  # a command arrived: publish at the next tick, whatever the schedule

        # The run; its scheduler and its allocator are wrapped in the override wrappers around the ones cfg names.
        self.sim = Simulation(cfg, wrap_scheduler=OverrideScheduler, wrap_allocator=OverrideAllocator)
        self.override: OverrideScheduler = self.sim.scheduler  # type: ignore[assignment]
        self.allocation: OverrideAllocator = self.sim.allocator  # type: ignore[assignment]
        self.sim.add_observer(_Changes(self._dirty))
        self.runner = RealtimeRunner(self.sim, check_speed(speed), paused=bool(paused),
                                     max_debt_s=1.0 / self.rate_hz)
        first = self.sim.view()
        self._prev_cells = [rv.cell for rv in first.robots]
        self._yaw = [0.0] * len(first.robots)

        self.finished = False
        self.error: str | None = None
        self.saved_to: Path | None = None
        self.result: RunResult | None = None
        self.commands: list[dict[str, Any]] = []  # every accepted command, overrides and controls alike
        self.wall_started: float | None = None
        self.ticks = 0
        self.published = 0
        self._history: list[list[float]] = []  # [t, done, mean_completion, mean_waiting, dapi]
        self._last_done = -1
        self._summary: dict[str, Any] = {}
        sc = self.sim.scenario
        self._map_msg = messages.map_msg(sc, self.sim.fleet.group_robots, len(self.sim.tasks))
        self._grid_msg = messages.occupancy_msg(sc.grid)

    # ------------------------------------------------------------------ lifecycle
    @property
    def speed(self) -> float:
        return self.runner.speed

    @property
    def paused(self) -> bool:
        return self.runner.paused

    @property
    def lag_s(self) -> float:
        return self.runner.lag_s

    @property
    def wall_running_s(self) -> float:
        return self.runner.running_wall_s

    def topic(self, name: str) -> str:
        return f"{self.prefix}/{name}"

    def install(self) -> LiveRun:
        """Advertise the topics and services on the hub and publish the map and a first state."""
        hub = self.hub
        for name in (*STATE_TOPICS, *STATIC_TOPICS):  # typed: every message is held to its definition;
            hub.advertise(self.topic(name), TYPES[name], latch=True, typed=True, exclusive=True)  # no fake state
        hub.publish(self.topic("map"), self._map_msg)
        hub.publish(self.topic("map/grid"), self._grid_msg)
        SupervisorServices(self).install(hub, self.guard, self.topic)
        self._post(self.messages())
        return self

    def start(self) -> LiveRun:
        """Start stepping on a background thread (idempotent)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="mrsched-live-run", daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout: float = 10.0) -> None:
        """Stop the run thread; an unfinished run is saved as it stands (if ``run_out`` is set)."""
        with self._cond:
            self._stop = True
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout)
        if not self.finished and self.run_out is not None and self.saved_to is None:
            self.save(self.run_out)

    def join(self, timeout: float | None = None) -> bool:
        """Wait for the run to finish; True if it did."""
        if self._thread is not None:
            self._thread.join(timeout)
        return self.finished

    def mark_dirty(self) -> None:
        """A command changed what the topics show: publish at the next tick."""
        self._dirty.set()
        with self._cond:
            self._cond.notify_all()

    # ------------------------------------------------------------------ commands (any thread)
    def pause(self, who: str = "supervisor") -> None:
        with self._cond:
            self.runner.pause()
            self._log_command({"what": "pause", "who": who})
            self._cond.notify_all()

    def resume(self, who: str = "supervisor") -> None:
        with self._cond:
            self.runner.resume()
            self._log_command({"what": "resume", "who": who})
            self._cond.notify_all()

    def set_speed(self, speed: Any, who: str = "supervisor") -> float:
        s = check_speed(speed)
        with self._cond:
            self.runner.set_speed(s)
            self._log_command({"what": "speed", "speed": s, "who": who})
            self._cond.notify_all()
        return s

    # Commands that act on the run are applied between two steps (under the run lock) and logged with the
    # simulated second before which they took effect, so ``mrsched run --replay`` applies them at the same point.
    def pin(self, drop: int, robot: int, who: str = "supervisor") -> None:
        """Serve ``robot`` next at ``drop`` (the wrapper applies it at that drop point's next service)."""
        with self._cond:
            self.sim.pin(drop, robot, who=who)
            self._log_command({"what": "pin", "drop": int(drop), "robot": int(robot), "who": who})

    def set_order(self, drop: int, kappa: list[int], services: int | None = None, who: str = "supervisor") -> None:
        with self._cond:
            self.sim.set_order(drop, kappa, services, who=who)
            self._log_command({"what": "order", "drop": int(drop), "kappa": [int(g) for g in kappa],
                               "services": services, "who": who})

    def clear(self, drop: int | None = None, who: str = "supervisor") -> None:
        with self._cond:
            self.sim.clear_overrides(drop, who=who)
            self._log_command({"what": "clear", "drop": drop, "who": who})

    def operator_fault(self, kind: str, target: Any, on: bool, who: str = "supervisor") -> dict[str, Any]:
        """Break/repair a robot, close/open a drop point, block/unblock cells (``[x, y]`` pairs) now."""
        with self._cond:
            entry = self.sim.inject_fault(kind, list(target) if kind == "cells" else target, on, who=who)
            if entry["changed"]:  # a command that changed nothing (closing a closed drop point) is not logged
                self._log_command({k: v for k, v in entry.items() if k != "changed"})
            return entry

    def move_task(self, task: int, robot: int, who: str = "supervisor") -> dict[str, Any]:
        """Move a queued task to another robot of the same group."""
        with self._cond:
            entry = self.sim.move_task(task, robot, who=who)
            self._log_command({k: v for k, v in entry.items() if k != "changed"})
            return entry

    def assign(self, task: int, robot: int, who: str = "supervisor") -> dict[str, Any]:
        """Give a released task that has not started (held or queued) to ``robot`` of its group."""
        with self._cond:
            entry = self.sim.assign(task, robot, who=who)
            self._log_command({"what": "assign", "task": entry["task"], "robot": entry["robot"], "who": who})
            return entry

    def hold_arrivals(self, seconds: Any, who: str = "supervisor") -> float:
        """Hold each arriving task for up to ``seconds`` (0: off) for the operator before the allocator decides."""
        with self._cond:
            s = self.sim.hold_arrivals(seconds, who=who)
            self._log_command({"what": "hold_arrivals", "seconds": s, "who": who})
            return s

    def save(self, out: Path | None = None) -> Path:
        """Write the run as it stands (records, summary, overrides, commands) to ``out`` or ``run_out``."""
        target = Path(out) if out is not None else self.run_out
        if target is None:
            raise InputError("no directory to save the run to (start the server with --run-out)")
        with self._cond:  # never in the middle of a step
            result = self._result()
            commands = list(self.commands)
        write_run(target, result)
        write_run_record(target, self._run_record(target))
        (target / "commands.json").write_text(json.dumps(commands, indent=2) + "\n")
        if not result.overrides:  # the file exists in every saved live run, empty or not
            (target / "overrides.json").write_text("[]\n")
        if result.faults is None:
            (target / "faults.json").write_text("[]\n")
        self.saved_to = target
        return target

    def _run_record(self, target: Path) -> dict[str, Any]:
        """run.json for ``mrsched run --replay``; a scenario given as an object is saved beside it."""
        cfg = self.cfg
        scenario = cfg.scenario
        if not isinstance(scenario, str):
            from mrsched.world.scenario import scenario_to_toml

            (target / "scenario.toml").write_text(scenario_to_toml(scenario))
            scenario = str(target / "scenario.toml")
        return run_record(scenario=scenario, overrides={}, planner=cfg.planner, scheduler=cfg.scheduler,
                          planner_options=cfg.planner_options, scheduler_options=cfg.scheduler_options,
                          tasks=cfg.tasks, seed=cfg.seed, allocator=cfg.allocator, supervised=True)

    def _result(self) -> RunResult:
        res = self.sim.result(wall_s=self.runner.running_wall_s)
        res.summary.update({"live": True, "speed": self.runner.speed, "commands": len(self.commands)})
        return res

    def _log_command(self, cmd: dict[str, Any]) -> None:
        cmd = {"t": float(self.sim.t), "wall": round(time.time(), 3), **cmd}
        self.commands.append(cmd)

    # ------------------------------------------------------------------ the run thread
    def _run(self) -> None:
        period = 1.0 / self.rate_hz
        while self.hub.loop is None and not self._stop:  # started before the server: wait for its loop
            time.sleep(0.02)
        runner = self.runner
        with self._cond:
            if not runner.paused:
                runner.resume()  # the clock starts now, not when the run was built
        self.wall_started = time.time()
        next_pub = time.monotonic()
        try:
            while True:
                with self._cond:
                    if self._stop:
                        return
                    if runner.paused:
                        self._cond.wait(period)
                        self._post(self.messages())
                        continue
                    runner.advance(max_wall_s=period)  # never longer than one publishing period unpublished
                    self.finished = runner.finished
                    frac = runner.fraction()
                if self.finished:  # saved first, then published: a client seeing "finished" sees where it went
                    self._finish()
                    return
                if time.monotonic() >= next_pub or self._dirty.is_set():
                    self._dirty.clear()
                    with self._cond:
                        self._post(self.messages(frac))
                    next_pub = max(next_pub + period, time.monotonic())
                wait = min(next_pub - time.monotonic(), runner.wait_s())
                with self._cond:
                    if not self._stop and wait > 0 and not self._dirty.is_set():
                        self._cond.wait(wait)
        except SimulationError as e:
            self.error = str(e)
            log.error("live run stopped: %s", e)
            self._post(self.messages())
        except Exception as e:  # a bug must not leave the console hanging without saying so
            self.error = f"{type(e).__name__}: {e}"
            log.exception("live run crashed")
            self._post(self.messages())

    def _finish(self) -> None:
        if self.run_out is not None:
            try:
                self.save(self.run_out)
            except OSError as e:
                self.error = f"could not save the run to {self.run_out}: {e}"
                log.error("%s", self.error)
        with self._cond:
            self.result = self._result()
            self._post(self.messages())
        log.info("live run finished at t=%d s; saved to %s", self.sim.t, self.saved_to)

    # ------------------------------------------------------------------ publishing (coalesced)
    def _post(self, msgs: dict[str, JsonDict]) -> None:
        """Hand the latest messages to the loop; replaces anything not yet sent."""
        box = self._outbox
        with box.lock:
            box.msgs.update(msgs)
            if box.scheduled:
                return
            box.scheduled = True
        self.hub.call_soon(self._flush)

    def _flush(self) -> None:
        box = self._outbox
        with box.lock:
            msgs, box.msgs = box.msgs, {}
            box.scheduled = False
        for name, msg in msgs.items():
            self.hub.publish(self.topic(name), msg)
        self.published += 1

    def messages(self, frac: float = 0.0) -> dict[str, JsonDict]:
        """Every state topic's message for the run as it stands (call between steps: run thread or lock)."""
        self.ticks += 1
        sim = self.sim
        view = sim.view()
        sc = sim.scenario
        t = float(view.t) + float(frac)
        self._yaw = messages.headings(sc.grid, self._prev_cells, view, self._yaw)
        self._prev_cells = [rv.cell for rv in view.robots]
        pending = [self.override.pending(j) for j in range(len(view.drops))]
        poses = robot_poses(sim)  # the kinematic model's continuous poses (None on the grid)
        return {
            "robots": messages.robots_msg(sc.grid, view, t, poses),
            "robots/poses": messages.poses_msg(sc.grid, view, self._yaw, t, poses),
            "drops": messages.drops_msg(sc, view, t, pending),
            "scheduler": messages.scheduler_msg(sc, self.override.base.name, view.scheduler, self.hide_truth),
            "metrics": messages.metrics_msg(view, t, self._running_summary(view), self._status()),
            "overrides": messages.overrides_msg(t, self.override.applied_overrides(), self.commands,
                                                self.allocation.applied_overrides(), view.held_tasks,
                                                self.allocation.pending()),
            "faults": messages.faults_msg(sc.grid, view, sim.fault_log() or []),
        }

    def _running_summary(self, view: SimView) -> dict[str, Any]:
        if view.done != self._last_done:  # the sums only change when a task completes
            self._last_done = view.done
            m = summarize_records(self.sim.records)
            self._summary = m
            self._history.append([float(view.t), view.done, m.get("mean_completion_s", 0.0),
                                  m.get("mean_waiting_s", 0.0), m.get("dapi", 0.0)])
            if len(self._history) > self.chart_points:
                self._history = self._history[::2]
        return self._summary

    def _status(self) -> dict[str, Any]:
        sim = self.sim
        status = "error" if self.error else "finished" if self.finished else "paused" if self.paused else "running"
        return {
            "status": status, "error": self.error, "speed": self.speed, "lag_s": round(self.lag_s, 2),
            "scenario": sim.scenario.name, "planner": sim.planner.name, "scheduler": self.override.base.name,
            "seed": sim.cfg.seed, "rate_hz": self.rate_hz, "ticks": self.ticks,
            "saved_to": None if self.saved_to is None else str(self.saved_to),
            "queues": queue_depths(self.hub),
            "history": self._history,  # rows of messages.HISTORY_COLUMNS
        }


def host_live_run(
    hub: Hub,
    guard: TokenGuard,
    *,
    scenario: str = "paper",
    planner: str = "astar",
    scheduler: str = "darts",
    tasks: int = 200,
    seed: int = 0,
    time_limit_s: float = 10.0,
    **options: Any,
) -> LiveRun:
    """Build, install and start a live run on ``hub`` for ``mrsched serve`` (``options`` as for LiveRun).

    Call it before the server starts: the run thread waits for the hub's loop before its first step, so the
    run's clock starts when the server does. Bad names and values raise InputError before anything starts.
    """
    from mrsched.planning.options import planner_options  # the one options builder run and bench use

    cfg = SimConfig(scenario=scenario, planner=planner, scheduler=scheduler, tasks=tasks, seed=seed,
                    planner_options=planner_options(planner, time_limit_s=float(time_limit_s)))
    return LiveRun(hub, cfg, guard, **options).install().start()
