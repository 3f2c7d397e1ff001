"""The ROS 2 action ``/mrsched/run``: a ROS client starts a simulation run, watches it and may cancel it.

Goal (``mrsched_msgs/action/Run``): ``scenario`` (a built-in name), ``planner``, ``scheduler`` (a spec such as
``darts`` or ``darts:discount=0.95``), ``tasks``, ``seed``; empty strings and a zero task count take the
defaults of ``mrsched run``, so the same options give the same run. Feedback: ``done``, ``total``,
``sim_time_s`` and ``progress`` (0–1), at most ``FEEDBACK_HZ`` times per wall second and once at the end. Result:
the run's summary as ``summary_json`` (what ``mrsched run --format json`` prints) and its headline metrics as
typed fields. A cancelled goal stops between two simulated seconds and returns the summary so far with
``finished: false``.

The run is the simulation's own loop (``Simulation.advance``), which checks the cancel request before every
step, in the worker thread the hub gives each goal; the feedback is an observer of the run.
One run at a time per hub: a second goal is aborted while one runs.

**Operator token.** A goal starts compute on the server, so with a :class:`TokenGuard` (``mrsched serve`` always
has one) it needs the operator token in the goal's ``token`` field, as every other operator command does;
without it, or with a wrong one, the goal is aborted (status 6) before anything runs. The token is never logged.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from typing import Any

from mrsched.errors import InputError
from mrsched.rosbridge.actions import GoalHandle
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import Hub, JsonDict, ServiceError
from mrsched.sim.observe import Observer

log = logging.getLogger(__name__)

RUN_ACTION = "/mrsched/run"
RUN_TYPE = "mrsched_msgs/action/Run"
FEEDBACK_HZ = 20.0
MAX_TASKS = 10_000
DEFAULTS = {"scenario": "paper", "planner": "astar", "scheduler": "fcfs", "tasks": 200, "seed": 0}
RESULT_METRICS = ("completion_s", "waiting_s", "dapi", "makespan_s", "throughput_per_h")


def _text(args: JsonDict, field: str) -> str:
    v = args.get(field, "")
    if v is None or v == "":
        return DEFAULTS[field]
    if not isinstance(v, str):
        raise InputError(f"must be a string, got {v!r}", where=f"goal.{field}")
    return v.strip()


def _count(args: JsonDict, field: str, lo: int, hi: int) -> int:
    v = args.get(field, 0)
    if v is None or (v == 0 and field == "tasks"):
        return DEFAULTS[field]
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise InputError(f"must be an integer in {lo}..{hi}, got {v!r}", where=f"goal.{field}")
    return v


def goal_config(args: JsonDict):
    """The ``SimConfig`` a goal asks for, checked; ``InputError`` naming the goal field otherwise."""
    from mrsched.scheduling import parse_scheduler_spec
    from mrsched.sim import SimConfig
    from mrsched.world.builtin import BUILTIN

    unknown = sorted(set(args) - set(DEFAULTS) - {"token"})
    if unknown:
        raise InputError(f"unknown field(s) {', '.join(unknown)}; a goal has {', '.join(DEFAULTS)} and token",
                         where="goal")
    scenario = _text(args, "scenario")
    if scenario not in BUILTIN:
        raise InputError(f"must be a built-in scenario ({', '.join(sorted(BUILTIN))}), got {scenario!r}",
                         where="goal.scenario")
    sched_name, sched_opts = parse_scheduler_spec(_text(args, "scheduler"))
    return SimConfig(scenario=scenario, planner=_text(args, "planner"), scheduler=sched_name,
                     tasks=_count(args, "tasks", 1, MAX_TASKS), seed=_count(args, "seed", 0, 2**32 - 1),
                     scheduler_options=dict(sched_opts))


def result_values(summary: dict[str, Any], finished: bool) -> JsonDict:
    """The action result: the whole summary as JSON text plus its headline metrics."""
    out: JsonDict = {"finished": finished, "summary_json": json.dumps(summary, ensure_ascii=True),
                     "tasks_done": int(summary.get("tasks_done", 0)), "sim_time_s": int(summary.get("sim_time_s", 0))}
    for key in RESULT_METRICS:
        out[key] = float(summary.get(key, 0.0))
    return out


class Feedback(Observer):
    """Sends a goal's feedback after a step, at most ``FEEDBACK_HZ`` times per wall second."""

    def __init__(self, goal: GoalHandle) -> None:
        self.goal = goal
        self.next = 0.0

    def after_step(self, sim: Any, more: bool) -> None:
        now = time.perf_counter()
        if more and now >= self.next:
            self.next = now + 1.0 / FEEDBACK_HZ
            self.send(sim)

    def send(self, sim: Any) -> None:
        total = len(sim.tasks)
        self.goal.feedback({"done": sim.done, "total": total, "sim_time_s": sim.t,
                            "progress": round(sim.done / total, 4) if total else 1.0})


class RunAction:
    """Serves ``/mrsched/run`` on a hub; ``install()`` registers it. With ``guard``, goals need its token."""

    def __init__(self, hub: Hub, name: str = RUN_ACTION, guard: TokenGuard | None = None) -> None:
        self.hub = hub
        self.name = name
        self.guard = guard
        self._busy = threading.Lock()

    def install(self) -> RunAction:
        self.hub.advertise_action(self.name, RUN_TYPE, self.execute)
        return self

    def execute(self, args: JsonDict, goal: GoalHandle) -> JsonDict:
        """Run one goal to its end or its cancellation (a worker thread)."""
        from mrsched.sim import Simulation

        if self.guard is not None:
            self.guard.check(args)  # ServiceError: aborted, nothing runs
        try:
            cfg = goal_config(args)
            cfg.check()
            sim = Simulation(cfg)
        except (InputError, ValueError) as e:
            raise ServiceError(str(e)) from None
        if not self._busy.acquire(blocking=False):
            raise ServiceError(f"{self.name}: a run is already in progress; cancel it or wait")
        try:
            return self._run(sim, goal)
        finally:
            self._busy.release()

    def _run(self, sim: Any, goal: GoalHandle) -> JsonDict:
        wall = time.perf_counter()
        asked = {k: v for k, v in goal.args.items() if k != "token"}  # the token never reaches the log
        log.info("%s: %s started", self.name, asked)
        feedback = sim.add_observer(Feedback(goal))
        sim.advance(stop=lambda: goal.cancel_requested)
        feedback.send(sim)
        finished = sim.finished
        result = sim.result(wall_s=time.perf_counter() - wall)
        log.info("%s: %s %s at t=%d s", self.name, asked, "finished" if finished else "cancelled", sim.t)
        return result_values(result.summary, finished)


def install_run_action(hub: Hub, guard: TokenGuard | None = None) -> RunAction:
    """Register ``/mrsched/run`` on ``hub``; with ``guard`` a goal needs the operator token (``cli/serve.py``)."""
    return RunAction(hub, guard=guard).install()
