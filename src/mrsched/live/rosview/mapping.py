"""The run as ROS 2 messages: typed topics for ROS tools (Foxglove, RViz, ``ros2 bag``) and for MCAP bags.

The supervisor console's own topics (``/mrsched/robots`` …, :mod:`mrsched.live.messages`) carry ``mrsched_msgs``
types shaped for its page. These carry standard ROS 2 types where one fits and ``mrsched_msgs`` types otherwise
(definitions in ``mrsched/msgs``), the same as the bags, built from the simulation's view by pure functions:

========================  =====================================  ==========================================
topic (under the prefix)  type                                   what
========================  =====================================  ==========================================
``poses``                 ``geometry_msgs/msg/PoseArray``        robot ``i`` at index ``i`` (x = column)
``plans``                 ``mrsched_msgs/msg/PlanArray``         each robot's planned cells
``markers``               ``visualization_msgs/msg/MarkerArray`` robots, bays, fixed-base robots (3-D panel)
``markers/static``        ``visualization_msgs/msg/MarkerArray`` walls, stations, labels (latched, once)
``drops``                 ``mrsched_msgs/msg/DropPointStateArray`` transfers, bays, waiting and held robots
``metrics``               ``mrsched_msgs/msg/Metrics``           the paper's sums so far, counters
``map``                   ``nav_msgs/msg/OccupancyGrid``         the grid (latched, once)
``robots/M<i>/path``      ``nav_msgs/msg/Path``                  robot M<i>'s planned path, one topic each
``tf``                    ``tf2_msgs/msg/TFMessage``             frame ``M<i>`` in ``map``: robot M<i>'s pose
========================  =====================================  ==========================================

A path's first pose is the robot's cell; pose ``k`` is stamped ``t + k``, the second the plan puts it there.

Under the kinematic model (docs/kinematics.md) ``poses`` and the robots' markers carry each robot's continuous
pose instead of its cell: position in the map frame's cell units (metres / ``cell_m``; x = column, y = row)
and its heading as a yaw quaternion about z (θ = 0 faces +x, θ = π/2 faces +y, down the rows).

:class:`RosViewPublisher` publishes them on a hub as typed topics (``/mrsched/ros/…``); it observes the
simulation it watches (after a step, at most ``rate_hz`` times per wall second): see :func:`attach_ros_view`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

from mrsched.live.rosview.markers import header, markers_msg, stamp, static_markers_msg
from mrsched.sim.metrics import summarize_records
from mrsched.sim.observe import Observer
from mrsched.sim.view import SimView
from mrsched.world.grid import Grid
from mrsched.world.scenario import Scenario

JsonDict = dict[str, Any]
PREFIX = "/mrsched/ros"
ROS_TYPES = {
    "poses": "geometry_msgs/msg/PoseArray",
    "plans": "mrsched_msgs/msg/PlanArray",
    "markers": "visualization_msgs/msg/MarkerArray",
    "markers/static": "visualization_msgs/msg/MarkerArray",
    "drops": "mrsched_msgs/msg/DropPointStateArray",
    "metrics": "mrsched_msgs/msg/Metrics",
    "map": "nav_msgs/msg/OccupancyGrid",
    "tf": "tf2_msgs/msg/TFMessage",
}
PATH_TYPE = "nav_msgs/msg/Path"  # one topic per robot (robot_path_topic), so not in ROS_TYPES (the bag's list)
PER_SECOND = ("poses", "plans", "markers", "drops", "metrics", "tf")  # what changes with the run
STATIC = ("map", "markers/static")  # what does not: sent once (latched)
IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


Pose2D = tuple[float, float, float]  # (x, y, θ) in cell units and radians


def _pose(grid: Grid, cell: int) -> JsonDict:
    x, y = grid.xy(cell)
    return {"position": {"x": float(x), "y": float(y), "z": 0.0}, "orientation": dict(IDENTITY)}


def _yaw_pose(x: float, y: float, theta: float) -> JsonDict:
    return {"position": {"x": float(x), "y": float(y), "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2.0), "w": math.cos(theta / 2.0)}}


def robot_poses(sim: Any) -> list[Pose2D] | None:
    """Each robot's continuous (x, y, θ) in cell units when ``sim``'s executor keeps poses (else None)."""
    poses = getattr(sim.executor, "poses", None)
    if not callable(poses):
        return None
    cell_m = sim.scenario.execution.kinematics.cell_m
    if getattr(sim.executor, "params", None) is not None:  # a registered base may have its own cell size
        cell_m = sim.executor.params.cell_m
    return [(x / cell_m, y / cell_m, th) for x, y, th in poses()]


def poses_msg(grid: Grid, view: SimView, poses: Sequence[Pose2D] | None = None) -> JsonDict:
    """``geometry_msgs/PoseArray``: robot ``i``'s cell at index ``i``, or its continuous pose and heading."""
    if poses is not None:
        return {"header": header(view.t), "poses": [_yaw_pose(*poses[rv.id]) for rv in view.robots]}
    return {"header": header(view.t), "poses": [_pose(grid, rv.cell) for rv in view.robots]}


def tf_msg(grid: Grid, view: SimView, poses: Sequence[Pose2D] | None = None) -> JsonDict:
    """``tf2_msgs/TFMessage``: one transform per robot, frame ``M<i>`` in ``map``, at its cell (identity
    rotation) or, under the kinematic model, at its continuous pose with its heading."""
    out = []
    for rv in view.robots:
        if poses is not None:
            x, y, th = poses[rv.id]
            rot = {"x": 0.0, "y": 0.0, "z": math.sin(th / 2.0), "w": math.cos(th / 2.0)}
        else:
            cx, cy = grid.xy(rv.cell)
            x, y, rot = float(cx), float(cy), dict(IDENTITY)
        out.append({"header": header(view.t), "child_frame_id": f"M{rv.id + 1}",
                    "transform": {"translation": {"x": float(x), "y": float(y), "z": 0.0}, "rotation": rot}})
    return {"transforms": out}


def remaining_plans(view: SimView) -> list[Sequence[int]]:
    """Each robot's cells from now on, as the view gives them (its cell alone if the view has no plan)."""
    return [rv.plan or (rv.cell,) for rv in view.robots]


def plans_msg(grid: Grid, view: SimView, plans: Sequence[Sequence[int]]) -> JsonDict:
    """``mrsched_msgs/PlanArray``: per robot its planned cells from now on, one per simulated second."""
    out = []
    for rv, cells in zip(view.robots, plans, strict=True):
        pts = []
        for c in cells:
            x, y = grid.xy(c)
            pts.append({"x": float(x), "y": float(y), "z": 0.0})
        out.append({"robot": f"M{rv.id + 1}", "group": rv.group, "state": rv.state.label, "task": rv.task,
                    "cells": pts})
    return {"header": header(view.t), "plans": out}


def robot_path_topic(robot: int) -> str:
    """The name (under the prefix) of robot ``robot``'s (0-based) ``nav_msgs/Path`` topic: ``robots/M1/path``."""
    return f"robots/M{robot + 1}/path"


def path_msg(grid: Grid, view: SimView, robot: int) -> JsonDict:
    """``nav_msgs/Path``: one robot's planned cells from its current cell on, pose ``k`` stamped ``t + k``."""
    rv = view.robots[robot]
    return {"header": header(view.t),
            "poses": [{"header": header(view.t + k), "pose": _pose(grid, c)}
                      for k, c in enumerate(rv.plan or (rv.cell,))]}


def path_messages(grid: Grid, view: SimView) -> dict[str, JsonDict]:
    """Every robot's ``nav_msgs/Path`` message, keyed by its topic name under the prefix."""
    return {robot_path_topic(rv.id): path_msg(grid, view, rv.id) for rv in view.robots}


def drops_msg(sc: Scenario, view: SimView) -> JsonDict:
    """``mrsched_msgs/DropPointStateArray``: each drop point's transfer, bay and queues."""
    t = view.t
    out = []
    for dv, d in zip(view.drops, sc.drops, strict=True):
        s = dv.serving
        span = 0.0 if s is None else max(1e-9, s.end_s - s.start_s)
        out.append({
            "id": dv.id, "name": d.name,
            "serving_robot": "" if s is None else f"M{s.robot + 1}",
            "serving_task": -1 if s is None else s.task,
            "transfer_start_s": 0.0 if s is None else float(s.start_s),
            "transfer_end_s": 0.0 if s is None else float(s.end_s),
            "transfer_progress": 0.0 if s is None else round(min(1.0, max(0.0, (t - s.start_s) / span)), 4),
            "bay_cells": len(d.bay), "bay_free": len(dv.bay_free),
            "waiting_robots": [f"M{w.robot + 1}" for w in dv.waiting],
            "waiting_since_s": [float(w.arrival_s) for w in dv.waiting],
            "holding_robots": [f"M{r + 1}" for r in dv.holding],
            "down": bool(dv.down),
        })
    return {"header": header(t), "drops": out}


def metrics_msg(view: SimView, records: Sequence[Any]) -> JsonDict:
    """``mrsched_msgs/Metrics``: the sums over the tasks completed so far and the run's counters."""
    m = summarize_records(list(records))
    c = view.counters
    return {
        "header": header(view.t), "tasks": view.total, "released": view.released, "tasks_done": view.done,
        "completion_s": float(m.get("completion_s", 0.0)), "waiting_s": float(m.get("waiting_s", 0.0)),
        "dapi": float(m.get("dapi", 0.0)), "mean_completion_s": float(m.get("mean_completion_s") or 0.0),
        "mean_waiting_s": float(m.get("mean_waiting_s") or 0.0),
        "waiting_now": sum(len(d.waiting) for d in view.drops), "collisions": c.collisions,
        "blocked_moves": c.blocked_moves, "fallbacks": c.fallbacks, "replans": c.replans,
    }


def occupancy_msg(grid: Grid) -> JsonDict:
    """``nav_msgs/OccupancyGrid``: free 0, obstacle 100; cell (x, y) is centred on (x, y)."""
    return {
        "header": header(0.0),
        "info": {"map_load_time": stamp(0.0), "resolution": 1.0, "width": grid.width, "height": grid.height,
                 "origin": {"position": {"x": -0.5, "y": -0.5, "z": 0.0}, "orientation": dict(IDENTITY)}},
        "data": [0 if f else 100 for f in grid.free.tolist()],
    }


def static_messages(sim: Any) -> dict[str, JsonDict]:
    """The messages sent once: the occupancy grid and the static markers."""
    return {"map": occupancy_msg(sim.scenario.grid), "markers/static": static_markers_msg(sim.scenario)}


def view_messages(sim: Any, view: SimView | None = None) -> dict[str, JsonDict]:
    """Every per-second topic's message for ``sim`` as it stands (call between steps)."""
    view = view if view is not None else sim.view()
    sc, grid = sim.scenario, sim.scenario.grid
    plans = remaining_plans(view)
    poses = robot_poses(sim)
    return {
        "poses": poses_msg(grid, view, poses),
        "plans": plans_msg(grid, view, plans),
        "markers": markers_msg(sc, view, plans, poses=poses),
        "drops": drops_msg(sc, view),
        "metrics": metrics_msg(view, sim.records),
        "tf": tf_msg(grid, view, poses),
    }


class RosViewPublisher(Observer):
    """Publishes the ROS view of ``sim`` on ``hub`` as typed, latched topics under ``prefix``.

    An observer of ``sim``: after a step it publishes when ``1 / rate_hz`` wall seconds have passed since the
    last publish, or when the run ends.
    """

    def __init__(self, hub: Any, sim: Any, *, prefix: str = PREFIX, rate_hz: float = 2.0) -> None:
        self.hub = hub
        self.sim = sim
        self.prefix = "/" + prefix.strip("/")
        self.period = 1.0 / rate_hz
        self._last = float("-inf")
        self.published = 0

    def topic(self, name: str) -> str:
        return f"{self.prefix}/{name}"

    def install(self) -> RosViewPublisher:
        for name, type_ in ROS_TYPES.items():
            self.hub.advertise(self.topic(name), type_, latch=True, typed=True, exclusive=True)
        for r in range(len(self.sim.view().robots)):
            self.hub.advertise(self.topic(robot_path_topic(r)), PATH_TYPE, latch=True, typed=True, exclusive=True)
        for name, msg in static_messages(self.sim).items():
            self.hub.publish(self.topic(name), msg)
        self.publish()
        return self

    def publish(self) -> None:
        view = self.sim.view()
        for name, msg in view_messages(self.sim, view).items():
            self.hub.publish(self.topic(name), msg)
        for name, msg in path_messages(self.sim.scenario.grid, view).items():
            self.hub.publish(self.topic(name), msg)
        self._last = time.monotonic()
        self.published += 1

    def after_step(self, sim: Any, more: bool) -> None:
        if not more or time.monotonic() - self._last >= self.period:
            self.publish()


def attach_ros_view(run: Any, *, prefix: str = PREFIX, rate_hz: float = 2.0) -> RosViewPublisher:
    """Publish a live run's ROS view: the publisher observes the run's simulation.

    ``run`` is a :class:`~mrsched.live.app.LiveRun` (anything with ``hub`` and ``sim``). The publisher runs on
    the run's own thread, after a step, so every message is one consistent moment of the run.
    """
    return run.sim.add_observer(RosViewPublisher(run.hub, run.sim, prefix=prefix, rate_hz=rate_hz).install())
