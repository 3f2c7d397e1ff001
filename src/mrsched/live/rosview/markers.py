"""The warehouse as ``visualization_msgs/MarkerArray``: walls, pickup stations, drop points with their bays, robots.

Two arrays: the static one (walls, stations, labels; once) and the dynamic one (bays, fixed-base robots, mobile
robots, planned paths; every update).

A pure function of the scenario and the simulation's view, so that Foxglove's (or RViz's) 3-D panel draws the
run from ``/mrsched/ros/markers`` or from a bag. Frame ``map``: x = column, y = row, one metre per cell, the
ground at z = 0. Colours: each group Ψ_i has one hue, used for its pickup station P_i, its robots and their
planned paths; a robot darkens while it carries a load; a drop point's fixed-base robot turns orange while it
serves, and its bay cells turn from green (free) to grey (taken).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from mrsched.sim.view import RobotState, SimView
from mrsched.world.scenario import Scenario

JsonDict = dict[str, Any]
FRAME = "map"
LINE_LIST, CUBE_LIST, SPHERE_LIST, TEXT = 5, 6, 7, 9
GROUP_RGB = ((0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16), (0.58, 0.4, 0.74),
             (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5), (0.74, 0.74, 0.13), (0.09, 0.75, 0.81))
LOADED = frozenset({RobotState.HOLDING, RobotState.TO_DROP, RobotState.IN_BAY, RobotState.SERVING})


def stamp(t: float) -> dict[str, int]:
    """A ROS 2 time (``builtin_interfaces/Time``) for ``t`` simulated seconds."""
    sec = int(t)
    return {"sec": sec, "nanosec": int(round((t - sec) * 1e9)) % 1_000_000_000}


def header(t: float) -> JsonDict:
    return {"stamp": stamp(t), "frame_id": FRAME}


def color(rgb: Sequence[float], a: float = 1.0, shade: float = 1.0) -> JsonDict:
    return {"r": rgb[0] * shade, "g": rgb[1] * shade, "b": rgb[2] * shade, "a": a}


def group_rgb(i: int) -> tuple[float, float, float]:
    return GROUP_RGB[i % len(GROUP_RGB)]


def point(x: float, y: float, z: float = 0.0) -> JsonDict:
    return {"x": float(x), "y": float(y), "z": float(z)}


def _marker(t: float, ns: str, mid: int, kind: int, *, x: float = 0.0, y: float = 0.0, z: float = 0.0,
            scale: Sequence[float] = (1.0, 1.0, 1.0), rgba: JsonDict | None = None,
            points: Sequence[JsonDict] = (), text: str = "") -> JsonDict:
    return {
        "header": header(t), "ns": ns, "id": mid, "type": kind, "action": 0,
        "pose": {"position": point(x, y, z), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
        "scale": {"x": float(scale[0]), "y": float(scale[1]), "z": float(scale[2])},
        "color": rgba or color((1.0, 1.0, 1.0)), "lifetime": {"sec": 0, "nanosec": 0}, "frame_locked": False,
        "points": list(points), "colors": [], "text": text, "mesh_resource": "", "mesh_use_embedded_materials": False,
    }


def _cells(sc: Scenario, cells: Sequence[int], z: float) -> list[JsonDict]:
    return [point(*sc.grid.xy(c), z) for c in cells]


def static_markers(sc: Scenario, t: float = 0.0) -> list[JsonDict]:
    """What does not move: walls, pickup stations (shelf and loading cells), drop-point bays, labels."""
    g = sc.grid
    walls = [c for c in range(g.size) if not g.free[c]]
    out = [_marker(t, "walls", 0, CUBE_LIST, scale=(1.0, 1.0, 0.6), rgba=color((0.35, 0.35, 0.4)),
                   points=_cells(sc, walls, 0.3))]
    for i, p in enumerate(sc.pickups):
        rgb = group_rgb(i)
        out.append(_marker(t, "stations", 2 * i, CUBE_LIST, scale=(0.9, 0.9, 0.05), rgba=color(rgb, 0.6),
                           points=_cells(sc, p.cells, 0.025)))
        if p.shelf:
            out.append(_marker(t, "stations", 2 * i + 1, CUBE_LIST, scale=(0.95, 0.95, 0.7), rgba=color(rgb),
                               points=_cells(sc, p.shelf, 0.35)))
        x, y = g.xy(p.cells[len(p.cells) // 2])
        out.append(_marker(t, "labels", i, TEXT, x=x, y=y, z=1.3, scale=(0.8, 0.8, 0.8), text=p.name))
    for j, d in enumerate(sc.drops):
        x, y = g.xy(d.base[len(d.base) // 2])
        out.append(_marker(t, "labels", 100 + j, TEXT, x=x, y=y, z=1.6, scale=(0.8, 0.8, 0.8), text=d.name))
    return out


def dynamic_markers(sc: Scenario, view: SimView, t: float, plans: Sequence[Sequence[int]] = (),
                    poses: Sequence[tuple[float, float, float]] | None = None) -> list[JsonDict]:
    """What changes each second: bay cells, fixed-base robots, mobile robots, planned paths. ``poses``
    (x, y, θ per robot, cell units): a continuous-pose executor's robots, drawn where they are, not at a cell.

    Shapes of one kind and colour share one list marker (ids stay fixed, an empty list draws nothing), so a
    second of the run is a few dozen markers whatever the fleet's size: bags stay small and quick to write.
    """
    g = sc.grid
    free_bay, taken_bay, idle, busy, down = [], [], [], [], []
    for dv, d in zip(view.drops, sc.drops, strict=True):
        free = set(dv.bay_free)
        for c in d.bay:
            (free_bay if c in free else taken_bay).append(point(*g.xy(c), 0.02))
        target = down if dv.down else busy if dv.serving is not None else idle
        target.extend(point(*g.xy(c), 0.5) for c in d.base)
    out = [
        _marker(t, "bays", 0, CUBE_LIST, scale=(0.9, 0.9, 0.04), rgba=color((0.2, 0.75, 0.3), 0.7), points=free_bay),
        _marker(t, "bays", 1, CUBE_LIST, scale=(0.9, 0.9, 0.04), rgba=color((0.55, 0.55, 0.55), 0.7),
                points=taken_bay),
        _marker(t, "fixed_base", 0, CUBE_LIST, scale=(0.9, 0.9, 1.0), rgba=color((0.3, 0.3, 0.35)), points=idle),
        _marker(t, "fixed_base", 1, CUBE_LIST, scale=(0.9, 0.9, 1.0), rgba=color((1.0, 0.55, 0.0)), points=busy),
        _marker(t, "fixed_base", 2, CUBE_LIST, scale=(0.9, 0.9, 1.0), rgba=color((0.6, 0.6, 0.6), 0.5), points=down),
    ]
    n_groups = len(sc.groups)
    empty: list[JsonDict] = []
    robots = [[list(empty), list(empty)] for _ in range(n_groups)]
    lines: list[list[JsonDict]] = [[] for _ in range(n_groups)]
    for i, rv in enumerate(view.robots):
        at = poses[rv.id][:2] if poses is not None else g.xy(rv.cell)
        robots[rv.group][rv.state in LOADED].append(point(*at, 0.4))
        cells = plans[i] if plans else ()
        for a, b in zip(cells, cells[1:], strict=False):
            lines[rv.group] += [point(*g.xy(a), 0.05), point(*g.xy(b), 0.05)]
    for gi in range(n_groups):
        rgb = group_rgb(gi)
        for loaded in (0, 1):
            out.append(_marker(t, "robots", 2 * gi + loaded, SPHERE_LIST, scale=(0.8, 0.8, 0.8),
                               rgba=color(rgb, 1.0, 0.6 if loaded else 1.0), points=robots[gi][loaded]))
        if plans:
            out.append(_marker(t, "plans", gi, LINE_LIST, scale=(0.12, 0.0, 0.0), rgba=color(rgb, 0.8),
                               points=lines[gi]))
    return out


def markers_msg(sc: Scenario, view: SimView, plans: Sequence[Sequence[int]] = (), t: float | None = None,
                poses: Sequence[tuple[float, float, float]] | None = None) -> JsonDict:
    """What changes, at ``view.t`` (or ``t``), as one ``visualization_msgs/MarkerArray``."""
    t = float(view.t if t is None else t)
    return {"markers": dynamic_markers(sc, view, t, plans, poses)}


def static_markers_msg(sc: Scenario, t: float = 0.0) -> JsonDict:
    """What does not change (walls, stations, labels) as one ``visualization_msgs/MarkerArray``, sent once.

    Kept apart from :func:`markers_msg` so that a viewer (and a bag) carries it once, not every second; a
    marker lives until it is replaced, so the two together draw the whole warehouse.
    """
    return {"markers": static_markers(sc, t)}
