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

Topics (all under ``prefix``, default ``/mrsched``; shapes in docs/supervisor.md):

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

Services (``prefix`` + name; every one needs the operator ``token``): ``override/pin``,
``override/set_order``, ``override/clear``, ``pause``, ``resume``, ``set_speed``, ``save``. Drop points,
robots and groups are 0-based indices in the protocol; the messages also carry the paper's names (D1, M1, Ψ1).
"""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mrsched.errors import InputError
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import CallContext, Hub, JsonDict, ServiceError
from mrsched.scheduling import make_scheduler
from mrsched.scheduling.override import OverrideScheduler
from mrsched.sim.config import SimConfig
from mrsched.sim.engine import STATE_NAMES, Simulation, SimulationError
from mrsched.sim.metrics import RunResult, summarize_records, write_run

log = logging.getLogger(__name__)

MIN_SPEED = 0.1
MAX_SPEED = 1000.0  # 1×–100× is the console's range; more is accepted for tests and demos
STATE_TOPICS = ("robots", "robots/poses", "drops", "scheduler", "metrics", "overrides")
TYPES = {
    "robots": "mrsched_msgs/FleetState",
    "robots/poses": "geometry_msgs/PoseArray",
    "drops": "mrsched_msgs/DropState",
    "scheduler": "mrsched_msgs/SchedulerState",
    "metrics": "mrsched_msgs/RunMetrics",
    "overrides": "mrsched_msgs/OverrideLog",
    "map": "mrsched_msgs/WarehouseMap",
    "map/grid": "nav_msgs/OccupancyGrid",
}
SERVICE_TYPE = "mrsched_msgs/SupervisorCommand"
# Yaw of a move (dx, dy) in the map frame (x = column, y = row).
_YAW = {(1, 0): 0.0, (0, 1): math.pi / 2, (-1, 0): math.pi, (0, -1): -math.pi / 2}


def check_speed(speed: Any) -> float:
    """A speed factor as a float in [MIN_SPEED, MAX_SPEED]; InputError otherwise."""
    try:
        s = float(speed)
    except (TypeError, ValueError):
        raise InputError(f"speed must be a number, got {speed!r}", where="--speed") from None
    if not (MIN_SPEED <= s <= MAX_SPEED) or math.isnan(s):
        raise InputError(f"speed must be in [{MIN_SPEED:g}, {MAX_SPEED:g}], got {speed!r}", where="--speed")
    return s


def queue_depths(hub: Hub) -> dict[str, int]:
    """The hub's outgoing queues right now (from ``Hub.stats()``): the longest, the total, the dropped count."""
    queues = hub.stats()["queues"].values()
    return {
        "connections": len(queues),
        "max": max((q["depth"] for q in queues), default=0),
        "total": sum(q["depth"] for q in queues),
        "dropped": sum(q["dropped"] for q in queues),
    }


def _stamp(t: float) -> dict[str, int]:
    secs = int(t)
    return {"secs": secs, "nsecs": int(round((t - secs) * 1e9))}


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
        self._speed = check_speed(speed)
        self._paused = bool(paused)
        self._stop = False
        self._cond = threading.Condition()
        self._thread: threading.Thread | None = None
        self._outbox = _Outbox(threading.Lock(), {})
        self._dirty = threading.Event()  # a command arrived: publish at the next tick, whatever the schedule

        # Build the run; the scheduler is the override wrapper around the named one.
        from mrsched.world.builtin import load_scenario
        from mrsched.world.scenario import Scenario

        sc = cfg.scenario if isinstance(cfg.scenario, Scenario) else load_scenario(cfg.scenario)
        base = make_scheduler(cfg.scheduler, true_p=sc.p, **cfg.scheduler_options)
        self.override = OverrideScheduler(base)
        self.sim = Simulation(SimConfig(**{**cfg.__dict__, "scenario": sc}), scheduler=self.override)
        self._prev_pos = list(self.sim.pos)
        self._yaw = [0.0] * self.sim.n

        self.finished = False
        self.error: str | None = None
        self.saved_to: Path | None = None
        self.result: RunResult | None = None
        self.commands: list[dict[str, Any]] = []  # every accepted command, overrides and controls alike
        self.wall_started: float | None = None
        self.wall_running_s = 0.0  # wall time spent not paused
        self.lag_s = 0.0  # simulated seconds behind the wall-clock target (the sim cannot keep up)
        self.ticks = 0
        self.published = 0
        self._history: list[list[float]] = []  # [t, done, mean_completion, mean_waiting, dapi]
        self._last_done = -1
        self._metrics_cache: dict[str, Any] = {}
        self._map_msg = self._build_map()
        self._grid_msg = self._build_occupancy()

    # ------------------------------------------------------------------ lifecycle
    @property
    def speed(self) -> float:
        return self._speed

    @property
    def paused(self) -> bool:
        return self._paused

    def topic(self, name: str) -> str:
        return f"{self.prefix}/{name}"

    def install(self) -> LiveRun:
        """Advertise the topics and services on the hub and publish the map and a first state."""
        hub = self.hub
        for name in (*STATE_TOPICS, "map", "map/grid"):
            hub.advertise(self.topic(name), TYPES[name], latch=True)
        hub.publish(self.topic("map"), self._map_msg)
        hub.publish(self.topic("map/grid"), self._grid_msg)
        services = {
            "override/pin": self._svc_pin,
            "override/set_order": self._svc_set_order,
            "override/clear": self._svc_clear,
            "pause": self._svc_pause,
            "resume": self._svc_resume,
            "set_speed": self._svc_set_speed,
            "save": self._svc_save,
        }
        for name, handler in services.items():
            # save writes files under the run lock: a worker thread, so the loop never waits for it
            hub.advertise_service(self.topic(name), SERVICE_TYPE, self.guard.require(handler),
                                  threaded=name == "save")
        self._post(self._build_state())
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

    # ------------------------------------------------------------------ controls (any thread)
    def pause(self, who: str = "supervisor") -> None:
        with self._cond:
            self._paused = True
            self._log_command({"what": "pause", "who": who})
            self._cond.notify_all()

    def resume(self, who: str = "supervisor") -> None:
        with self._cond:
            self._paused = False
            self._log_command({"what": "resume", "who": who})
            self._cond.notify_all()

    def set_speed(self, speed: Any, who: str = "supervisor") -> float:
        s = check_speed(speed)
        with self._cond:
            self._speed = s
            self._log_command({"what": "speed", "speed": s, "who": who})
            self._cond.notify_all()
        return s

    def pin(self, drop: int, robot: int, who: str = "supervisor") -> None:
        """Serve ``robot`` next at ``drop`` (the wrapper applies it at that drop point's next service)."""
        self.override.pin(drop, robot, who=who, t=float(self.sim.t))
        self._log_command({"what": "pin", "drop": int(drop), "robot": int(robot), "who": who})

    def set_order(self, drop: int, kappa: list[int], services: int | None = None, who: str = "supervisor") -> None:
        self.override.set_order(drop, kappa, services, who=who, t=float(self.sim.t))
        self._log_command({"what": "order", "drop": int(drop), "kappa": [int(g) for g in kappa],
                           "services": services, "who": who})

    def clear(self, drop: int | None = None, who: str = "supervisor") -> None:
        self.override.clear(drop, who=who, t=float(self.sim.t))
        self._log_command({"what": "clear", "drop": drop, "who": who})

    def save(self, out: Path | None = None) -> Path:
        """Write the run as it stands (records, summary, overrides, commands) to ``out`` or ``run_out``."""
        target = Path(out) if out is not None else self.run_out
        if target is None:
            raise InputError("no directory to save the run to (start the server with --run-out)")
        with self._cond:  # never in the middle of a step
            result = self._result()
            commands = list(self.commands)
        write_run(target, result)
        (target / "commands.json").write_text(json.dumps(commands, indent=2) + "\n")
        if not result.overrides:  # the file exists in every saved live run, empty or not
            (target / "overrides.json").write_text("[]\n")
        self.saved_to = target
        return target

    def _result(self) -> RunResult:
        res = self.sim.result(wall_s=self.wall_running_s)
        res.summary.update({"live": True, "speed": self._speed, "commands": len(self.commands)})
        return res

    def _log_command(self, cmd: dict[str, Any]) -> None:
        cmd = {"t": float(self.sim.t), "wall": round(time.time(), 3), **cmd}
        self.commands.append(cmd)

    # ------------------------------------------------------------------ the run thread
    def _run(self) -> None:
        period = 1.0 / self.rate_hz
        while self.hub.loop is None and not self._stop:  # started before the server: wait for its loop
            time.sleep(0.02)
        sim = self.sim
        budget = 0.0  # simulated seconds owed to the wall clock
        last = time.monotonic()
        self.wall_started = time.time()
        next_pub = last
        try:
            while True:
                with self._cond:
                    if self._stop:
                        return
                    if self._paused:
                        self._cond.wait(period)
                        last = time.monotonic()
                        budget = 0.0
                        self._post(self._build_state())
                        continue
                    now = time.monotonic()
                    self.wall_running_s += now - last
                    budget += (now - last) * self._speed
                    last = now
                    cutoff = now + period  # never step longer than one publishing period without publishing
                    while budget >= 1.0:
                        if not sim.step():
                            break
                        budget -= 1.0
                        if time.monotonic() > cutoff:
                            break
                    if sim.finished:
                        self.finished = True
                    # Behind by more than a period's worth: the sim cannot keep up; drop the debt, report lag.
                    cap = max(1.0, self._speed * period)
                    self.lag_s = max(0.0, budget - 1.0)
                    if budget > cap:
                        budget = cap
                    frac = budget if not self.finished else 0.0
                if time.monotonic() >= next_pub or self.finished or self._dirty.is_set():
                    self._dirty.clear()
                    self._post(self._build_state(frac))
                    next_pub = max(next_pub + period, time.monotonic())
                if self.finished:
                    self._finish()
                    return
                wait = next_pub - time.monotonic()
                if self._speed > 0 and budget < 1.0:
                    wait = min(wait, (1.0 - budget) / self._speed)
                with self._cond:
                    if not self._stop and wait > 0:
                        self._cond.wait(wait)
        except SimulationError as e:
            self.error = str(e)
            log.error("live run stopped: %s", e)
            self._post(self._build_state())
        except Exception as e:  # a bug must not leave the console hanging without saying so
            self.error = f"{type(e).__name__}: {e}"
            log.exception("live run crashed")
            self._post(self._build_state())

    def _finish(self) -> None:
        if self.run_out is not None:
            try:
                self.save(self.run_out)
            except OSError as e:
                self.error = f"could not save the run to {self.run_out}: {e}"
                log.error("%s", self.error)
        with self._cond:
            self.result = self._result()
        self._post(self._build_state())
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

    def _build_state(self, frac: float = 0.0) -> dict[str, JsonDict]:
        """Every state topic's message for the simulation as it stands now (run thread, under the lock)."""
        self.ticks += 1
        sim = self.sim
        t = float(sim.t) + float(frac)
        robots = self._robots(sim)
        return {
            "robots": {"t": t, "robots": robots},
            "robots/poses": self._poses(sim, t),
            "drops": self._drops(sim, t),
            "scheduler": self._scheduler(),
            "metrics": self._metrics(sim, t),
            "overrides": {"t": t, "applied": list(self.override.log), "commands": list(self.commands)},
        }

    def _robots(self, sim: Simulation) -> list[JsonDict]:
        out = []
        for r in range(sim.n):
            c = sim.pos[r]
            x, y = sim.grid.xy(c)
            p = self._prev_pos[r]
            if p != c:
                px, py = sim.grid.xy(p)
                self._yaw[r] = _YAW.get((x - px, y - py), self._yaw[r])
                self._prev_pos[r] = c
            k = sim.cur_task[r]
            gi = sim.robot_group[r]
            out.append({"id": r, "name": f"M{r + 1}", "group": gi, "x": x, "y": y,
                        "state": STATE_NAMES[sim.state[r]], "task": k,
                        "drop": sim.tasks[k].drop if k >= 0 else -1, "queued": len(sim.queue[r])})
        return out

    def _poses(self, sim: Simulation, t: float) -> JsonDict:
        poses = []
        for r in range(sim.n):
            x, y = sim.grid.xy(sim.pos[r])
            yaw = self._yaw[r]
            poses.append({"position": {"x": float(x), "y": float(y), "z": 0.0},
                          "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}})
        return {"header": {"seq": self.ticks, "stamp": _stamp(t), "frame_id": "map"}, "poses": poses}

    def _drops(self, sim: Simulation, t: float) -> JsonDict:
        service = sim.scenario.service_time_s
        snap_kappa = self._kappa()
        out = []
        for j, d in enumerate(sim.scenario.drops):
            r = sim.serving[j]
            serving = None
            if r >= 0:
                k = sim.cur_task[r]
                end = float(sim.serve_end[j])
                start = end - service
                serving = {"robot": r, "name": f"M{r + 1}", "group": sim.robot_group[r], "task": k,
                           "start_s": start, "end_s": end,
                           "progress": round(min(1.0, max(0.0, (t - start) / service)), 3)}
            queue = [{"robot": w.robot, "name": f"M{w.robot + 1}", "group": w.group, "task": w.task,
                      "arrival_s": w.arrival_s, "waited_s": round(t - w.arrival_s, 1)} for w in sim.waiting[j]]
            pend = self.override.pending(j)
            kappa = snap_kappa[j] if snap_kappa is not None else None
            out.append({"id": j, "name": d.name, "bay": [list(sim.grid.xy(c)) for c in d.bay],
                        "base": [list(sim.grid.xy(c)) for c in d.base], "serving": serving, "queue": queue,
                        "bay_free": len(sim.bay_free[j]), "kappa": kappa, "pending": pend})
        return {"t": t, "service_time_s": service, "drops": out}

    def _kappa(self) -> list[list[int]] | None:
        """Each drop point's κ (the base scheduler's), or None for schedulers without one."""
        snap = self.override.base.snapshot() or {}
        nd = len(self.sim.scenario.drops)
        if "kappa_by_drop" in snap:
            return [list(map(int, k)) for k in snap["kappa_by_drop"]]
        if "kappa" in snap:
            return [list(map(int, snap["kappa"])) for _ in range(nd)]
        return None

    def _scheduler(self) -> JsonDict:
        snap = self.override.snapshot() or {}
        est = snap.get("estimates")
        return {
            "name": self.override.base.name,
            "kappa": snap.get("kappa"),
            "kappa_by_drop": snap.get("kappa_by_drop"),
            "estimates": None if est is None else [round(float(x), 4) for x in est],
            "true_p": None if self.hide_truth else [float(x) for x in self.sim.scenario.p],
            "hidden": self.hide_truth,
            "groups": [g.name for g in self.sim.scenario.groups],
            "overrides": snap.get("overrides", {}),
        }

    def _metrics(self, sim: Simulation, t: float) -> JsonDict:
        if sim.done != self._last_done:  # the sums only change when a task completes
            self._last_done = sim.done
            m = summarize_records(sim.records)
            self._metrics_cache = {k: m.get(k) for k in (
                "tasks", "tasks_done", "completion_s", "waiting_s", "dapi", "dapi_task", "mean_completion_s",
                "mean_waiting_s", "mean_dapi", "makespan_s", "throughput_per_h")}
            self._history.append([float(sim.t), sim.done, m.get("mean_completion_s", 0.0),
                                  m.get("mean_waiting_s", 0.0), m.get("dapi", 0.0)])
            if len(self._history) > self.chart_points:
                self._history = self._history[:: 2]
        waiting = sum(len(w) for w in sim.waiting)
        status = "error" if self.error else "finished" if self.finished else "paused" if self._paused else "running"
        return {
            "t": t, **self._metrics_cache, "released": sim.next_task, "waiting_now": waiting,
            "collisions": sim.stats["collisions"], "fallbacks": sim.stats["fallbacks"],
            "status": status, "error": self.error, "speed": self._speed, "lag_s": round(self.lag_s, 2),
            "scenario": sim.scenario.name, "planner": sim.planner.name, "scheduler": self.override.base.name,
            "seed": sim.cfg.seed, "rate_hz": self.rate_hz, "ticks": self.ticks,
            "saved_to": None if self.saved_to is None else str(self.saved_to),
            "queues": queue_depths(self.hub),
            "history": {"columns": ["t", "tasks_done", "mean_completion_s", "mean_waiting_s", "dapi"],
                        "rows": self._history},
        }

    def _build_map(self) -> JsonDict:
        sim, sc = self.sim, self.sim.scenario
        g = sim.grid
        rows = ["".join("." if g.free[r * g.width + c] else "@" for c in range(g.width)) for r in range(g.height)]
        xy = g.xy
        return {
            "width": g.width, "height": g.height, "rows": rows,
            "pickups": [{"id": i, "name": p.name, "cells": [list(xy(c)) for c in p.cells],
                         "shelf": [list(xy(c)) for c in p.shelf]} for i, p in enumerate(sc.pickups)],
            "drops": [{"id": j, "name": d.name, "bay": [list(xy(c)) for c in d.bay],
                       "base": [list(xy(c)) for c in d.base]} for j, d in enumerate(sc.drops)],
            "groups": [{"id": i, "name": grp.name, "parking": [list(xy(c)) for c in grp.parking],
                        "robots": sim.group_robots[i]} for i, grp in enumerate(sc.groups)],
            "robots": [{"id": r, "name": f"M{r + 1}", "group": sim.robot_group[r]} for r in range(sim.n)],
            "scenario": sc.name, "tasks": len(sim.tasks), "service_time_s": sc.service_time_s,
        }

    def _build_occupancy(self) -> JsonDict:
        g = self.sim.grid
        return {
            "header": {"seq": 0, "stamp": _stamp(0.0), "frame_id": "map"},
            "info": {"map_load_time": _stamp(0.0), "resolution": 1.0, "width": g.width, "height": g.height,
                     "origin": {"position": {"x": -0.5, "y": -0.5, "z": 0.0},
                                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}},
            "data": [0 if f else 100 for f in g.free.tolist()],
        }

    # ------------------------------------------------------------------ services (loop thread)
    @staticmethod
    def _who(args: JsonDict, ctx: CallContext) -> str:
        who = args.get("who")
        if not isinstance(who, str) or not who.strip():
            who = "operator"
        return f"{who.strip()[:64]}@{ctx.client or 'server'}"

    @staticmethod
    def _int(args: JsonDict, key: str, *, optional: bool = False) -> int | None:
        v = args.get(key)
        if v is None and optional:
            return None
        if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v:
            raise ServiceError(f"field {key!r} must be an integer, got {v!r}")
        return int(v)

    def _guarded(self, fn: Any, *a: Any, **kw: Any) -> Any:
        if self.finished:
            raise ServiceError("the run has finished")
        try:
            return fn(*a, **kw)
        except InputError as e:
            raise ServiceError(str(e)) from None

    def _svc_pin(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        drop, robot = self._int(args, "drop"), self._int(args, "robot")
        self._guarded(self.pin, drop, robot, who=self._who(args, ctx))
        self._dirty.set()
        return {"ok": True, "t": float(self.sim.t), "pending": self.override.pending(drop)}

    def _svc_set_order(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        drop = self._int(args, "drop")
        kappa = args.get("kappa")
        if not isinstance(kappa, list):
            raise ServiceError(f"field 'kappa' must be a list of group indices, got {kappa!r}")
        services = self._int(args, "services", optional=True)
        if services == 0:
            services = None  # 0 = until cleared (ROS messages have no null)
        self._guarded(self.set_order, drop, kappa, services, who=self._who(args, ctx))
        self._dirty.set()
        return {"ok": True, "t": float(self.sim.t), "pending": self.override.pending(drop)}

    def _svc_clear(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        drop = self._int(args, "drop", optional=True)
        if drop is not None and drop < 0:
            drop = None  # -1 = every drop point
        self._guarded(self.clear, drop, who=self._who(args, ctx))
        self._dirty.set()
        return {"ok": True, "t": float(self.sim.t)}

    def _svc_pause(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        self._guarded(self.pause, who=self._who(args, ctx))
        return {"ok": True, "t": float(self.sim.t), "paused": True}

    def _svc_resume(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        self._guarded(self.resume, who=self._who(args, ctx))
        return {"ok": True, "t": float(self.sim.t), "paused": False}

    def _svc_set_speed(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        s = self._guarded(self.set_speed, args.get("speed"), who=self._who(args, ctx))
        return {"ok": True, "t": float(self.sim.t), "speed": s}

    def _svc_save(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        try:
            path = self.save()
        except (InputError, OSError) as e:
            raise ServiceError(str(e)) from None
        return {"ok": True, "path": str(path)}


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
    cfg = SimConfig(scenario=scenario, planner=planner, scheduler=scheduler, tasks=tasks, seed=seed,
                    planner_options={"time_limit_s": float(time_limit_s)})
    return LiveRun(hub, cfg, guard, **options).install().start()
