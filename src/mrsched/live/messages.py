"""The simulation's view as supervisor messages: pure functions from a :class:`~mrsched.sim.view.SimView` (and
the static scenario) to the messages the console's topics carry, each shaped to its ``mrsched_msgs``
definition (``mrsched/msgs/mrsched_msgs/msg``; the topics are typed, so the hub holds every message to it).
Cells go out as ``mrsched_msgs/Cell`` ``{x, y}``; "none" is -1 for an index and an empty array otherwise (an
optional message is a ``T[<=1]`` array, the ROS 2 idiom).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from mrsched.live.rosview.mapping import occupancy_msg
from mrsched.live.rosview.markers import header, stamp
from mrsched.sim.view import SimView
from mrsched.world.grid import Grid
from mrsched.world.scenario import Scenario

__all__ = ["occupancy_msg", "stamp"]

JsonDict = dict[str, Any]
METRIC_KEYS = ("tasks", "tasks_done", "completion_s", "waiting_s", "dapi", "dapi_task", "mean_completion_s",
               "mean_waiting_s", "mean_dapi", "makespan_s", "throughput_per_h")
HISTORY_COLUMNS = ("t", "tasks_done", "mean_completion_s", "mean_waiting_s", "dapi")
# Yaw of a move (dx, dy) in the map frame (x = column, y = row).
_YAW = {(1, 0): 0.0, (0, 1): math.pi / 2, (-1, 0): math.pi, (0, -1): -math.pi / 2}


def _i(v: Any) -> int:
    """An index on the wire: -1 for none."""
    return -1 if v is None else int(v)


def cell(x: int, y: int) -> JsonDict:
    return {"x": int(x), "y": int(y)}


def cells_xy(grid: Grid, cells: Sequence[int]) -> list[JsonDict]:
    """Grid cells on the wire: ``[{x, y}, ...]``."""
    return [cell(*grid.xy(c)) for c in cells]


def pairs_xy(pairs: Sequence[Sequence[int]]) -> list[JsonDict]:
    """``[x, y]`` pairs (as the simulator logs them) on the wire."""
    return [cell(x, y) for x, y in pairs]


def headings(grid: Grid, prev: Sequence[int], view: SimView, yaw: Sequence[float]) -> list[float]:
    """Each robot's yaw along its last move: unchanged for a robot that stayed in ``prev``'s cell."""
    out = list(yaw)
    for rv in view.robots:
        p = prev[rv.id]
        if p != rv.cell:
            (x, y), (px, py) = grid.xy(rv.cell), grid.xy(p)
            out[rv.id] = _YAW.get((x - px, y - py), out[rv.id])
    return out


def robots_msg(grid: Grid, view: SimView, t: float,
               poses: Sequence[tuple[float, float, float]] | None = None) -> JsonDict:
    """``robots`` (mrsched_msgs/FleetState): every mobile robot with its cell, state, task, drop point, queue;
    with ``poses`` (the kinematic model's x, y, θ per robot, cell units) also where it is between cells."""
    robots = []
    for rv in view.robots:
        x, y = grid.xy(rv.cell)
        px, py, th = poses[rv.id] if poses is not None else (float(x), float(y), 0.0)
        robots.append({"id": rv.id, "name": f"M{rv.id + 1}", "group": rv.group, "x": x, "y": y,
                       "continuous": poses is not None, "px": float(px), "py": float(py), "theta": float(th),
                       "state": rv.state.label, "task": _i(rv.task), "drop": _i(rv.drop), "queued": len(rv.queue),
                       "queue": list(rv.queue), "broken": rv.broken, "slow_every": rv.slow_every})
    return {"t": t, "robots": robots}


def poses_msg(grid: Grid, view: SimView, yaw: Sequence[float], t: float,
              continuous: Sequence[tuple[float, float, float]] | None = None) -> JsonDict:
    """``robots/poses`` (geometry_msgs/PoseArray): robot ``i`` at index ``i``, frame ``map``, yaw along its move;
    under the kinematic model (``continuous``) its pose between cells and its heading."""
    poses = []
    for rv in view.robots:
        x, y = grid.xy(rv.cell)
        a = yaw[rv.id]
        if continuous is not None:
            x, y, a = continuous[rv.id]
        poses.append({"position": {"x": float(x), "y": float(y), "z": 0.0},
                      "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(a / 2), "w": math.cos(a / 2)}})
    return {"header": header(t), "poses": poses}


def kappa_by_drop(snapshot: JsonDict, n_drops: int) -> list[list[int]] | None:
    """Each drop point's κ from a scheduler snapshot, or None for schedulers without one."""
    if snapshot.get("kappa_by_drop") is not None:
        return [list(map(int, k)) for k in snapshot["kappa_by_drop"]]
    if snapshot.get("kappa") is not None:
        return [list(map(int, snapshot["kappa"])) for _ in range(n_drops)]
    return None


def pending_msg(pending: Mapping[str, Any]) -> JsonDict:
    """mrsched_msgs/PendingOverrides from the override wrapper's ``pending(drop)``."""
    o = pending.get("order")
    order = [] if o is None else [{"kappa": [int(g) for g in o["kappa"]], "remaining": _i(o.get("remaining"))}]
    return {"pins": [int(r) for r in pending.get("pins", [])], "order": order}


def drops_msg(sc: Scenario, view: SimView, t: float, pending: Sequence[Mapping[str, Any]]) -> JsonDict:
    """``drops`` (mrsched_msgs/DropState): per drop point the transfer, the waiting bay, κ, pending overrides."""
    grid = sc.grid
    kappa = kappa_by_drop(view.scheduler, len(sc.drops))
    group = {rv.id: rv.group for rv in view.robots}
    out = []
    for dv, d in zip(view.drops, sc.drops, strict=True):
        serving = []
        if dv.serving is not None:
            s = dv.serving
            span = max(1e-9, s.end_s - s.start_s)
            serving = [{"robot": s.robot, "name": f"M{s.robot + 1}", "group": group[s.robot], "task": s.task,
                        "start_s": s.start_s, "end_s": s.end_s,
                        "progress": round(min(1.0, max(0.0, (t - s.start_s) / span)), 3)}]
        queue = [{"robot": w.robot, "name": f"M{w.robot + 1}", "group": w.group, "task": w.task,
                  "arrival_s": w.arrival_s, "waited_s": round(t - w.arrival_s, 1)} for w in dv.waiting]
        out.append({"id": dv.id, "name": d.name, "bay": cells_xy(grid, d.bay), "base": cells_xy(grid, d.base),
                    "serving": serving, "queue": queue, "bay_free": len(dv.bay_free), "down": dv.down,
                    "kappa": [] if kappa is None else kappa[dv.id], "pending": pending_msg(pending[dv.id])})
    return {"t": t, "service_time_s": sc.service_time_s, "drops": out}


def scheduler_msg(sc: Scenario, name: str, snapshot: JsonDict, hide_truth: bool) -> JsonDict:
    """``scheduler`` (mrsched_msgs/SchedulerState): κ, the estimates and (unless hidden) the true demand."""
    est = snapshot.get("estimates")
    kbd = snapshot.get("kappa_by_drop")
    ov = snapshot.get("overrides") or {}
    pins, orders = ov.get("pins", {}), ov.get("orders", {})
    pending = [pending_msg({"pins": pins.get(str(j), []), "order": orders.get(str(j))}) for j in range(len(sc.drops))]
    return {
        "name": name,
        "kappa": [int(g) for g in snapshot.get("kappa") or []],
        "kappa_by_drop": [{"kappa": [int(g) for g in k]} for k in kbd or []],
        "estimates": [] if est is None else [round(float(x), 4) for x in est],
        "true_p": [] if hide_truth else [float(x) for x in sc.p],
        "hidden": bool(hide_truth),
        "groups": [g.name for g in sc.groups],
        "pending": pending,
        "applied": int(ov.get("applied", 0)),
    }


def map_msg(sc: Scenario, group_robots: Sequence[Sequence[int]], tasks: int) -> JsonDict:
    """``map`` (mrsched_msgs/WarehouseMap, latched once): the grid rows, pickups, drop points, groups, robots."""
    g = sc.grid
    rows = ["".join("." if g.free[r * g.width + c] else "@" for c in range(g.width)) for r in range(g.height)]
    robots = sorted((r, gi) for gi, rs in enumerate(group_robots) for r in rs)
    return {
        "width": g.width, "height": g.height, "rows": rows,
        "pickups": [{"id": i, "name": p.name, "cells": cells_xy(g, p.cells), "shelf": cells_xy(g, p.shelf)}
                    for i, p in enumerate(sc.pickups)],
        "drops": [{"id": j, "name": d.name, "bay": cells_xy(g, d.bay), "base": cells_xy(g, d.base)}
                  for j, d in enumerate(sc.drops)],
        "groups": [{"id": i, "name": grp.name, "parking": cells_xy(g, grp.parking), "robots": list(group_robots[i])}
                   for i, grp in enumerate(sc.groups)],
        "robots": [{"id": r, "name": f"M{r + 1}", "group": gi} for r, gi in robots],
        "scenario": sc.name, "tasks": tasks, "service_time_s": sc.service_time_s,
    }


def metrics_msg(view: SimView, t: float, summary: Mapping[str, Any], run: Mapping[str, Any]) -> JsonDict:
    """``metrics`` (mrsched_msgs/RunMetrics): the running task metrics (``summary``: summarize_records so far;
    a metric not yet defined is 0), counters, and the run's status (``run``, as ``LiveRun._status`` gives it)."""
    history = [dict(zip(HISTORY_COLUMNS, row, strict=True)) for row in run.get("history", [])]
    return {"t": t, **{k: summary.get(k) or 0 for k in METRIC_KEYS}, "released": view.released,
            "waiting_now": sum(len(d.waiting) for d in view.drops),
            "collisions": view.counters.collisions, "fallbacks": view.counters.fallbacks,
            **{k: v for k, v in run.items() if k != "history"},
            "error": run.get("error") or "", "saved_to": run.get("saved_to") or "", "history": history}


def applied_msg(entry: Mapping[str, Any]) -> JsonDict:
    """mrsched_msgs/AppliedOverride from the override wrapper's log entry."""
    return {**{k: entry[k] for k in ("t", "who", "what", "drop", "robot", "task", "group", "base_robot",
                                     "base_task", "overrode")},
            "commanded_t": float(entry.get("commanded_t") or 0.0),
            "kappa": [int(g) for g in entry.get("kappa") or []], "remaining": _i(entry.get("remaining"))}


def assignment_msg(entry: Mapping[str, Any]) -> JsonDict:
    """mrsched_msgs/TaskAssignment from the allocation override's log entry (``from`` is ``from_robot``)."""
    return {"t": float(entry["t"]), "who": entry["who"], "what": entry["what"], "task": int(entry["task"]),
            "robot": int(entry["robot"]), "base_robot": int(entry["base_robot"]), "from_robot": int(entry["from"]),
            "overrode": bool(entry["overrode"]), "commanded_t": float(entry.get("commanded_t") or 0.0)}


def command_msg(cmd: Mapping[str, Any]) -> JsonDict:
    """mrsched_msgs/Command from a logged command (commands.json's entry); unused fields -1, 0 or empty."""
    what = str(cmd.get("what", ""))
    target = cmd.get("target")
    out: JsonDict = {"t": float(cmd.get("t") or 0.0), "wall": float(cmd.get("wall") or 0.0), "what": what,
                     "who": str(cmd.get("who") or ""), "drop": _i(cmd.get("drop")), "robot": _i(cmd.get("robot")),
                     "task": _i(cmd.get("task")), "from_robot": _i(cmd.get("from")),
                     "kappa": [int(g) for g in cmd.get("kappa") or []], "services": _i(cmd.get("services")),
                     "speed": float(cmd.get("speed") or 0.0), "seconds": float(cmd.get("seconds") or 0.0),
                     "cells": [], "reallocated": [{"task": int(r["task"]), "from_robot": int(r["from"]),
                                                   "to_robot": int(r["to"])} for r in cmd.get("reallocated") or []]}
    if what.endswith("_cells"):
        out["cells"] = pairs_xy(target or [])
    elif what.endswith("_robot"):
        out["robot"] = _i(target)
    elif what.endswith("_drop"):
        out["drop"] = _i(target)
    return out


#: How many of the latest log entries (overrides, commands, hand assignments, faults) a state message carries. The
#: messages go out at every tick, so the whole history would grow through a long session; the totals say how many
#: there are, and the saved run (overrides.json, commands.json, faults.json) holds them all.
LOG_TAIL = 50


def _tail(log: Sequence[Mapping[str, Any]], n: int = LOG_TAIL) -> Sequence[Mapping[str, Any]]:
    return log[-n:] if len(log) > n else log


def overrides_msg(t: float, applied: Sequence[Mapping[str, Any]], commands: Sequence[Mapping[str, Any]],
                  assigned: Sequence[Mapping[str, Any]], held: Sequence[int],
                  allocation: Mapping[str, Any]) -> JsonDict:
    """``overrides`` (mrsched_msgs/OverrideLog): the latest overrides applied, commands and hand assignments
    (:data:`LOG_TAIL` of each, with their totals), the held tasks and the allocation override's state."""
    hand = sorted((int(k), int(r)) for k, r in allocation.get("assigned", {}).items())
    return {"t": t, "applied": [applied_msg(e) for e in _tail(applied)],
            "commands": [command_msg(c) for c in _tail(commands)],
            "assigned": [assignment_msg(e) for e in _tail(assigned)], "held": [int(k) for k in held],
            "allocation": {"hold_s": float(allocation.get("hold_s") or 0.0),
                           "tasks": [k for k, _ in hand], "robots": [r for _, r in hand]},
            "applied_total": len(applied), "commands_total": len(commands), "assigned_total": len(assigned)}


def fault_event_msg(e: Mapping[str, Any]) -> JsonDict:
    """mrsched_msgs/FaultEvent from the fault log (faults.json's entry); ``end_s`` -1 while it lasts."""
    end = e.get("end_s")
    return {"t_s": float(e["t_s"]), "end_s": -1.0 if end is None else float(end), "kind": str(e["kind"]),
            "target": str(e["target"]), "source": str(e.get("source") or ""), "who": str(e.get("who") or ""),
            "every": int(e.get("every") or 0), "cells": pairs_xy(e.get("cells") or []),
            "robots_inside": [int(r) for r in e.get("robots_inside") or []]}


def faults_msg(grid: Grid, view: SimView, log: Sequence[Mapping[str, Any]]) -> JsonDict:
    """``faults`` (mrsched_msgs/FaultState): broken and slow robots, closed drop points, blocked cells, and the
    latest :data:`LOG_TAIL` faults of the log with its total."""
    return {
        "t": float(view.t),
        "broken": [rv.id for rv in view.robots if rv.broken],
        "slow": [{"robot": rv.id, "every": rv.slow_every} for rv in view.robots if rv.slow_every > 1],
        "closed_drops": [dv.id for dv in view.drops if dv.down],
        "blocked_cells": cells_xy(grid, view.blocked_cells),
        "log": [fault_event_msg(e) for e in _tail(log)],
        "log_total": len(log),
    }
