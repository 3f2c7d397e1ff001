"""The simulation's view as supervisor messages: pure functions from a :class:`~mrsched.sim.view.SimView` (and
the static scenario) to the JSON the topics carry (shapes in docs/supervisor.md). Cells go out as ``[x, y]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from mrsched.sim.view import SimView
from mrsched.world.grid import Grid
from mrsched.world.scenario import Scenario

JsonDict = dict[str, Any]
METRIC_KEYS = ("tasks", "tasks_done", "completion_s", "waiting_s", "dapi", "dapi_task", "mean_completion_s",
               "mean_waiting_s", "mean_dapi", "makespan_s", "throughput_per_h")
# Yaw of a move (dx, dy) in the map frame (x = column, y = row).
_YAW = {(1, 0): 0.0, (0, 1): math.pi / 2, (-1, 0): math.pi, (0, -1): -math.pi / 2}


def stamp(t: float) -> dict[str, int]:
    """A ROS time stamp for ``t`` seconds."""
    secs = int(t)
    return {"secs": secs, "nsecs": int(round((t - secs) * 1e9))}


def cells_xy(grid: Grid, cells: Sequence[int]) -> list[list[int]]:
    """Cells on the wire: ``[[x, y], ...]``."""
    return [list(grid.xy(c)) for c in cells]


def headings(grid: Grid, prev: Sequence[int], view: SimView, yaw: Sequence[float]) -> list[float]:
    """Each robot's yaw along its last move: unchanged for a robot that stayed in ``prev``'s cell."""
    out = list(yaw)
    for rv in view.robots:
        p = prev[rv.id]
        if p != rv.cell:
            (x, y), (px, py) = grid.xy(rv.cell), grid.xy(p)
            out[rv.id] = _YAW.get((x - px, y - py), out[rv.id])
    return out


def robots_msg(grid: Grid, view: SimView, t: float) -> JsonDict:
    """``robots``: every mobile robot with its cell, state, task, drop point and queue length."""
    robots = []
    for rv in view.robots:
        x, y = grid.xy(rv.cell)
        robots.append({"id": rv.id, "name": f"M{rv.id + 1}", "group": rv.group, "x": x, "y": y,
                       "state": rv.state.label, "task": rv.task, "drop": rv.drop, "queued": len(rv.queue),
                       "queue": list(rv.queue), "broken": rv.broken, "slow_every": rv.slow_every})
    return {"t": t, "robots": robots}


def poses_msg(grid: Grid, view: SimView, yaw: Sequence[float], t: float, seq: int) -> JsonDict:
    """``robots/poses`` (geometry_msgs/PoseArray): robot ``i`` at index ``i``, frame ``map``."""
    poses = []
    for rv in view.robots:
        x, y = grid.xy(rv.cell)
        a = yaw[rv.id]
        poses.append({"position": {"x": float(x), "y": float(y), "z": 0.0},
                      "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(a / 2), "w": math.cos(a / 2)}})
    return {"header": {"seq": seq, "stamp": stamp(t), "frame_id": "map"}, "poses": poses}


def kappa_by_drop(snapshot: JsonDict, n_drops: int) -> list[list[int]] | None:
    """Each drop point's κ from a scheduler snapshot, or None for schedulers without one."""
    if "kappa_by_drop" in snapshot:
        return [list(map(int, k)) for k in snapshot["kappa_by_drop"]]
    if "kappa" in snapshot:
        return [list(map(int, snapshot["kappa"])) for _ in range(n_drops)]
    return None


def drops_msg(sc: Scenario, view: SimView, t: float, pending: Sequence[JsonDict]) -> JsonDict:
    """``drops``: per drop point the transfer (from its recorded start), the waiting bay, κ, pending overrides."""
    grid, service = sc.grid, sc.service_time_s
    kappa = kappa_by_drop(view.scheduler, len(sc.drops))
    group = {rv.id: rv.group for rv in view.robots}
    out = []
    for dv, d in zip(view.drops, sc.drops, strict=True):
        serving = None
        if dv.serving is not None:
            s = dv.serving
            span = max(1e-9, s.end_s - s.start_s)
            serving = {"robot": s.robot, "name": f"M{s.robot + 1}", "group": group[s.robot], "task": s.task,
                       "start_s": s.start_s, "end_s": s.end_s,
                       "progress": round(min(1.0, max(0.0, (t - s.start_s) / span)), 3)}
        queue = [{"robot": w.robot, "name": f"M{w.robot + 1}", "group": w.group, "task": w.task,
                  "arrival_s": w.arrival_s, "waited_s": round(t - w.arrival_s, 1)} for w in dv.waiting]
        out.append({"id": dv.id, "name": d.name, "bay": cells_xy(grid, d.bay), "base": cells_xy(grid, d.base),
                    "serving": serving, "queue": queue, "bay_free": len(dv.bay_free), "down": dv.down,
                    "kappa": None if kappa is None else kappa[dv.id], "pending": pending[dv.id]})
    return {"t": t, "service_time_s": service, "drops": out}


def scheduler_msg(sc: Scenario, name: str, snapshot: JsonDict, hide_truth: bool) -> JsonDict:
    """``scheduler``: κ, the estimates and (unless hidden, as in study mode) the true demand."""
    est = snapshot.get("estimates")
    return {
        "name": name,
        "kappa": snapshot.get("kappa"),
        "kappa_by_drop": snapshot.get("kappa_by_drop"),
        "estimates": None if est is None else [round(float(x), 4) for x in est],
        "true_p": None if hide_truth else [float(x) for x in sc.p],
        "hidden": bool(hide_truth),
        "groups": [g.name for g in sc.groups],
        "overrides": snapshot.get("overrides", {}),
    }


def map_msg(sc: Scenario, group_robots: Sequence[Sequence[int]], tasks: int) -> JsonDict:
    """``map`` (latched once): the grid rows, pickup points, drop points, groups and robots."""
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


def occupancy_msg(grid: Grid) -> JsonDict:
    """``map/grid`` (nav_msgs/OccupancyGrid): free cells 0, obstacles 100, 1 m cells, origin at (−0.5, −0.5)."""
    return {
        "header": {"seq": 0, "stamp": stamp(0.0), "frame_id": "map"},
        "info": {"map_load_time": stamp(0.0), "resolution": 1.0, "width": grid.width, "height": grid.height,
                 "origin": {"position": {"x": -0.5, "y": -0.5, "z": 0.0},
                            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}},
        "data": [0 if f else 100 for f in grid.free.tolist()],
    }


def metrics_msg(view: SimView, t: float, summary: JsonDict, run: JsonDict) -> JsonDict:
    """``metrics``: the running task metrics (``summary``: summarize_records so far), counters, run status."""
    return {"t": t, **{k: summary.get(k) for k in METRIC_KEYS}, "released": view.released,
            "waiting_now": sum(len(d.waiting) for d in view.drops),
            "collisions": view.counters.collisions, "fallbacks": view.counters.fallbacks, **run}


def faults_msg(grid: Grid, view: SimView, log: Sequence[JsonDict]) -> JsonDict:
    """``faults``: broken and slow robots, closed drop points, blocked cells (``[x, y]``) and every fault so far."""
    return {
        "t": float(view.t),
        "broken": [rv.id for rv in view.robots if rv.broken],
        "slow": [{"robot": rv.id, "every": rv.slow_every} for rv in view.robots if rv.slow_every > 1],
        "closed_drops": [dv.id for dv in view.drops if dv.down],
        "blocked_cells": cells_xy(grid, view.blocked_cells),
        "log": list(log),
    }
