"""Scenarios: a warehouse map with stations, robot groups and the task-generation parameters (docs/design.md §1).

A scenario file is TOML; coordinates are MovingAI ``[x, y]`` = ``[col, row]``. See docs/scenarios.md.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mrsched.errors import InputError
from mrsched.fields import check_fields
from mrsched.types import Cell
from mrsched.world import execution as _ex
from mrsched.world.grid import Grid
from mrsched.world.movingai import parse_map, read_map


@dataclass
class PickupPoint:
    """Pickup point P_i: its loading cells, one per robot of group Ψ_i (robot k of the group loads at cell k)."""

    name: str
    cells: list[Cell]
    shelf: list[Cell] = field(default_factory=list)  # blocked cells drawn as the station itself


@dataclass
class DropPoint:
    """Drop point D_j: the fixed-base robot's cells and the waiting-bay cells within its reach."""

    name: str
    base: list[Cell]
    bay: list[Cell]
    queue: list[Cell] = field(default_factory=list)  # aisle cells to wait in when the bay is full (hold = "queue")


@dataclass
class Group:
    """Group Ψ_i of homogeneous mobile robots; only it carries loads from P_i. One parking cell per robot."""

    name: str
    parking: list[Cell]

    @property
    def size(self) -> int:
        return len(self.parking)


@dataclass
class DemandShift:
    """Non-stationary demand: from task index ``after_tasks`` on, pickup points are drawn with ``p``."""

    after_tasks: int
    p: tuple[float, ...]


@dataclass
class Scenario:
    """Everything the simulator needs to build the world and the task stream."""

    name: str
    grid: Grid
    pickups: list[PickupPoint]
    drops: list[DropPoint]
    groups: list[Group]
    p: tuple[float, ...]
    drop_table: tuple[tuple[float, ...], ...]
    arrival_rate_per_s: float
    service_time_s: int = 55
    load_time_s: int = 5
    shift: DemandShift | None = None
    description: str = ""
    execution: _ex.ExecutionModel = field(default_factory=_ex.ExecutionModel)  # [execution]: off by default
    faults: _ex.FaultSpec = field(default_factory=_ex.FaultSpec)  # [faults]: none by default
    hold: str = "at_pickup"  # [stations] hold: where a loaded robot waits for a full bay ("at_pickup" | "queue")
    arrival: str = "poisson"  # [task] arrival: "poisson" (at arrival_rate_per_s) | "closed" (one per finished task)

    @property
    def n_robots(self) -> int:
        return sum(g.size for g in self.groups)

    def robot_groups(self) -> list[int]:
        """Group index of each robot, robots numbered group by group (M1.. in the paper)."""
        return [gi for gi, g in enumerate(self.groups) for _ in range(g.size)]

    def validate(self, source: str = "scenario") -> None:
        """Raise ``InputError`` naming the first inconsistency (probabilities, cells, reachability)."""
        validate_scenario(self, source)


#: How tasks are released: ``poisson`` at their generated times (``arrival_rate_per_s``); ``closed``: the fleet
#: size's worth at the start and one more each time one is done, so tasks in flight stay equal to the fleet.
ARRIVALS = ("poisson", "closed")


# --- validation ---------------------------------------------------------------------------------------
def _check_probs(values: tuple[float, ...], where: str) -> None:
    if any((not math.isfinite(v)) or v < 0 for v in values):
        raise InputError(f"probabilities must be finite and non-negative, got {list(values)}", where=where)
    s = sum(values)
    if abs(s - 1.0) > 1e-6:
        raise InputError(f"probabilities sum to {s:.6g}, not 1: {list(values)}", where=where)


def validate_scenario(sc: Scenario, source: str = "scenario") -> None:
    """Check a scenario; every message names the field and value at fault."""
    g = sc.grid
    k = len(sc.groups)
    if k == 0:
        raise InputError("no groups", where=f"{source}: groups")
    if len(sc.pickups) != k:
        raise InputError(f"{len(sc.pickups)} pickup points for {k} groups (group Ψ_i serves P_i)",
                         where=f"{source}: pickups")
    if not sc.drops:
        raise InputError("no drop points", where=f"{source}: drops")
    if len(sc.p) != k:
        raise InputError(f"{len(sc.p)} probabilities for {k} pickup points", where=f"{source}: task.p")
    _check_probs(sc.p, f"{source}: task.p")
    if len(sc.drop_table) != k:
        raise InputError(f"drop table has {len(sc.drop_table)} rows, expected {k}", where=f"{source}: task.drop_table")
    for i, row in enumerate(sc.drop_table):
        if len(row) != len(sc.drops):
            raise InputError(f"row {i} has {len(row)} entries for {len(sc.drops)} drop points",
                             where=f"{source}: task.drop_table[{i}]")
        _check_probs(row, f"{source}: task.drop_table[{i}]")
    if sc.shift is not None:
        if len(sc.shift.p) != k:
            raise InputError(f"{len(sc.shift.p)} probabilities for {k} pickup points", where=f"{source}: task.shift.p")
        _check_probs(sc.shift.p, f"{source}: task.shift.p")
        if sc.shift.after_tasks < 0:
            raise InputError(f"after_tasks must be >= 0, got {sc.shift.after_tasks}",
                             where=f"{source}: task.shift.after_tasks")
    if sc.arrival not in ARRIVALS:
        raise InputError(f"must be \"poisson\" or \"closed\", got {sc.arrival!r}", where=f"{source}: task.arrival")
    if sc.arrival == "poisson" and not (math.isfinite(sc.arrival_rate_per_s) and sc.arrival_rate_per_s > 0):
        raise InputError(f"must be > 0, got {sc.arrival_rate_per_s}", where=f"{source}: task.arrival_rate_per_s")
    if sc.service_time_s < 1:
        raise InputError(f"must be >= 1, got {sc.service_time_s}", where=f"{source}: task.service_time_s")
    if sc.load_time_s < 0:
        raise InputError(f"must be >= 0, got {sc.load_time_s}", where=f"{source}: task.load_time_s")

    def where_cell(kind: str, c: Cell) -> str:
        x, y = g.xy(c)
        return f"{source}: {kind} [{x}, {y}]"

    seen: dict[Cell, str] = {}

    def claim(kind: str, c: Cell) -> None:
        if not (0 <= c < g.size) or not g.free[c]:
            raise InputError("cell is an obstacle or off the map", where=where_cell(kind, c))
        if c in seen:
            raise InputError(f"cell already used by {seen[c]}", where=where_cell(kind, c))
        seen[c] = kind

    for gi, grp in enumerate(sc.groups):
        if grp.size == 0:
            raise InputError("group has no robots", where=f"{source}: groups[{gi}] ({grp.name})")
        for c in grp.parking:
            claim(f"groups[{gi}].parking", c)
        pk = sc.pickups[gi]
        if not pk.cells:  # fewer cells than robots: they are shared, robots queue for one (sim/stations.py)
            raise InputError(f"no loading cells for the {grp.size} robots of {grp.name}",
                             where=f"{source}: pickups[{gi}] ({pk.name})")
        for c in pk.cells:
            claim(f"pickups[{gi}].cells", c)
    for dj, d in enumerate(sc.drops):
        if not d.bay:
            raise InputError("drop point has no waiting-bay cells", where=f"{source}: drops[{dj}] ({d.name})")
        for c in d.bay:
            claim(f"drops[{dj}].bay", c)
        for c in d.queue:
            claim(f"drops[{dj}].queue", c)
    if sc.hold not in ("at_pickup", "queue"):
        raise InputError(f"must be \"at_pickup\" or \"queue\", got {sc.hold!r}", where=f"{source}: stations.hold")
    if sc.hold == "queue" and not any(d.queue for d in sc.drops):
        raise InputError("hold = \"queue\" but no drop point has queue cells", where=f"{source}: stations.hold")
    # Reachability: every parking cell must reach its loading cells, every bay, and back.
    bays = [c for d in sc.drops for c in (*d.bay, *d.queue)]
    for gi, grp in enumerate(sc.groups):
        home = grp.parking[0]
        dist_home = g.dist(home)
        targets = [(f"pickups[{gi}].cells", c) for c in sc.pickups[gi].cells[: grp.size]]
        targets += [(f"groups[{gi}].parking", c) for c in grp.parking]
        targets += [("drops.bay", c) for c in bays]
        for kind, c in targets:
            if dist_home[c] == np.iinfo(np.int32).max:
                x, y = g.xy(home)
                raise InputError(f"unreachable from parking [{x}, {y}] of {grp.name}", where=where_cell(kind, c))


# --- TOML ---------------------------------------------------------------------------------------------
#: The fields each table knows; any other key is refused with the nearest known one (mrsched.fields).
#: Extend these when a table gains a field.
TOP_FIELDS = ["name", "description", "map", "task", "pickups", "drops", "groups", "execution", "faults", "stations",
              "kinematics"]
MAP_FIELDS = ["file", "rows"]
TASK_FIELDS = ["arrival", "arrival_rate_per_s", "service_time_s", "load_time_s", "p", "drop_table", "shift"]
SHIFT_FIELDS = ["after_tasks", "p"]
PICKUP_FIELDS = ["name", "cells", "shelf"]
DROP_FIELDS = ["name", "base", "bay", "queue"]
STATIONS_FIELDS = ["hold"]
GROUP_FIELDS = ["name", "parking"]


def _table(raw: Any, where: str) -> dict:
    if not isinstance(raw, dict):
        raise InputError(f"expected a table, got {raw!r}", where=where)
    return raw


def _tables(raw: Any, known: list[str], source: str, name: str) -> list[dict]:
    """An array of tables (``[[drops]]``), each checked for unknown fields."""
    if not isinstance(raw, list):
        raise InputError(f"expected an array of tables [[{name}]], got {raw!r}", where=f"{source}: {name}")
    for i, item in enumerate(raw):
        _table(item, f"{source}: {name}[{i}]")
        check_fields(item, known, f"{source}: {name}[{i}]", f"{name}[{i}]")
    return raw


def _text(raw: Any, where: str) -> str:
    if not isinstance(raw, str):
        raise InputError(f"must be a string, got {raw!r}", where=where)
    return raw


def _xy(item: Any, where: str) -> tuple[int, int]:
    if not (isinstance(item, list) and len(item) == 2 and all(type(v) is int for v in item)):
        raise InputError(f"expected [x, y] integers, got {item!r}", where=where)
    return item[0], item[1]


def _cells(grid: Grid, raw: Any, where: str) -> list[Cell]:
    """A cell list: ``[x, y]`` items and ``{from = [x0, y0], to = [x1, y1]}`` rectangles (row by row)."""
    if not isinstance(raw, list):
        raise InputError(f"expected a list of [x, y], got {raw!r}", where=where)
    out = []
    for item in raw:
        if isinstance(item, dict):
            if set(item) != {"from", "to"}:
                raise InputError(f"a rectangle is {{from = [x0, y0], to = [x1, y1]}}, got {item!r}", where=where)
            (x0, y0), (x1, y1) = _xy(item["from"], where), _xy(item["to"], where)
            if x1 < x0 or y1 < y0:
                raise InputError(f"rectangle 'to' [{x1}, {y1}] is left of or above 'from' [{x0}, {y0}]", where=where)
            xys = [(x, y) for y in range(y0, y1 + 1) for x in range(x0, x1 + 1)]
        else:
            xys = [_xy(item, where)]
        for x, y in xys:
            if not grid.in_bounds(y, x):
                raise InputError(f"[{x}, {y}] is off the {grid.width}x{grid.height} map", where=where)
            out.append(grid.cell(y, x))
    return out


def _need(d: dict, key: str, where: str) -> Any:
    if key not in d:
        raise InputError(f"missing field {key!r}", where=where)
    return d[key]


def _floats(raw: Any, where: str) -> tuple[float, ...]:
    if not isinstance(raw, list) or not all(isinstance(v, (int, float)) for v in raw):
        raise InputError(f"expected a list of numbers, got {raw!r}", where=where)
    return tuple(float(v) for v in raw)


def _whole_seconds(raw: Any, where: str) -> int:
    """Times are whole simulation steps of 1 s: refuse 55.5 rather than silently truncating it."""
    if isinstance(raw, bool) or not isinstance(raw, int):
        if isinstance(raw, float) and raw.is_integer():
            return int(raw)
        raise InputError(f"must be a whole number of seconds, got {raw!r}", where=where)
    return raw


def scenario_from_dict(data: dict[str, Any], source: str = "scenario", base_dir: Path | None = None) -> Scenario:
    """Build and validate a scenario from parsed TOML (see docs/scenarios.md for the fields)."""
    check_fields(data, TOP_FIELDS, source)
    mp = _table(_need(data, "map", source), f"{source}: map")
    check_fields(mp, MAP_FIELDS, f"{source}: [map]", "map")
    if "file" in mp:
        path = Path(_text(mp["file"], f"{source}: map.file"))
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        grid = read_map(path)
    elif "rows" in mp:
        rows = mp["rows"]
        if not isinstance(rows, list) or not rows or not all(isinstance(r, str) for r in rows):
            raise InputError("expected a non-empty list of strings", where=f"{source}: map.rows")
        text = f"type octile\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n" + "\n".join(rows)
        grid = parse_map(text, source=f"{source}: map.rows")
    else:
        raise InputError("needs 'file' (a MovingAI .map) or 'rows' (inline)", where=f"{source}: map")

    drops_raw = _tables(_need(data, "drops", source), DROP_FIELDS, source, "drops")
    # Fixed-base robots stand on their base cells: block them before anything else is checked.
    free = grid.free.reshape(grid.height, grid.width).copy()
    drops = []
    for j, d in enumerate(drops_raw):
        w = f"{source}: drops[{j}]"
        base = _cells(grid, d.get("base", []), w + ".base")
        for c in base:
            free.flat[c] = False
        drops.append((str(d.get("name", f"D{j + 1}")), base, d, w))
    grid = Grid(free)
    drop_points = [DropPoint(name, base, _cells(grid, _need(d, "bay", w), w + ".bay"),
                             _cells(grid, d.get("queue", []), w + ".queue")) for name, base, d, w in drops]
    stations = _table(data.get("stations", {}), f"{source}: stations")
    check_fields(stations, STATIONS_FIELDS, f"{source}: [stations]", "stations")

    pickups = []
    for i, pk in enumerate(_tables(_need(data, "pickups", source), PICKUP_FIELDS, source, "pickups")):
        w = f"{source}: pickups[{i}]"
        pickups.append(PickupPoint(str(pk.get("name", f"P{i + 1}")), _cells(grid, _need(pk, "cells", w), w + ".cells"),
                                   _cells(grid, pk.get("shelf", []), w + ".shelf")))
    groups = []
    for i, gr in enumerate(_tables(_need(data, "groups", source), GROUP_FIELDS, source, "groups")):
        w = f"{source}: groups[{i}]"
        groups.append(Group(str(gr.get("name", f"Ψ{i + 1}")), _cells(grid, _need(gr, "parking", w), w + ".parking")))

    task = _table(_need(data, "task", source), f"{source}: task")
    tw = f"{source}: task"
    check_fields(task, TASK_FIELDS, f"{source}: [task]", "task")
    p = _floats(_need(task, "p", tw), tw + ".p")
    table_raw = _need(task, "drop_table", tw)
    if not isinstance(table_raw, list):
        raise InputError("expected a list of rows", where=tw + ".drop_table")
    table = tuple(_floats(row, f"{tw}.drop_table[{i}]") for i, row in enumerate(table_raw))
    shift = None
    if "shift" in task:
        sh = _table(task["shift"], tw + ".shift")
        check_fields(sh, SHIFT_FIELDS, f"{source}: [task.shift]", "task.shift")
        after = _need(sh, "after_tasks", tw + ".shift")
        if isinstance(after, bool) or not isinstance(after, int):
            raise InputError(f"must be a whole number of tasks, got {after!r}", where=tw + ".shift.after_tasks")
        shift = DemandShift(after,
                            _floats(_need(sh, "p", tw + ".shift"), tw + ".shift.p"))
    arrival = task.get("arrival", "poisson")
    if arrival not in ARRIVALS:
        raise InputError(f"must be \"poisson\" or \"closed\", got {arrival!r}", where=tw + ".arrival")
    # a closed workload releases tasks as others finish: its rate is not needed (and unused if given)
    rate = _need(task, "arrival_rate_per_s", tw) if arrival == "poisson" else task.get("arrival_rate_per_s", 0.0)
    if isinstance(rate, bool) or not isinstance(rate, (int, float)):
        raise InputError(f"must be a number, got {rate!r}", where=tw + ".arrival_rate_per_s")
    service = _whole_seconds(task.get("service_time_s", 55), tw + ".service_time_s")
    load = _whole_seconds(task.get("load_time_s", 5), tw + ".load_time_s")
    sc = Scenario(
        name=_text(data.get("name", source), f"{source}: name"),
        grid=grid,
        pickups=pickups,
        drops=drop_points,
        groups=groups,
        p=p,
        drop_table=table,
        arrival_rate_per_s=float(rate),
        service_time_s=service,
        load_time_s=load,
        shift=shift,
        description=_text(data.get("description", ""), f"{source}: description"),
        hold=_text(stations.get("hold", "at_pickup"), f"{source}: stations.hold"),
        arrival=arrival,
    )
    sc.validate(source)
    sc.execution = _ex.execution_from_dict(data.get("execution"), source, data.get("kinematics"))
    sc.faults = _ex.faults_from_dict(data.get("faults"), source, n_robots=sc.n_robots, n_drops=len(sc.drops),
                                     width=grid.width, height=grid.height, free=grid.free)
    return sc


MAX_TOML_BYTES = 64 * 1024 * 1024  # the largest scenario file read (an inline 1000×1000 map is about 1 MB)


def read_scenario_toml(path: str | Path) -> dict[str, Any]:
    """The parsed TOML of a scenario file, not yet checked (InputError if unreadable or not TOML)."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read scenario: {e.strerror}", where=str(p)) from None
    if len(raw) > MAX_TOML_BYTES:
        raise InputError(f"scenario file is larger than {MAX_TOML_BYTES // 2**20} MiB", where=str(p))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(f"scenario file is not UTF-8 text (byte {e.start})", where=str(p)) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"not valid TOML: {str(e).splitlines()[0] if str(e) else 'parse error'}",
                         where=str(p)) from None
    except RecursionError:
        raise InputError("not valid TOML: nested too deep", where=str(p)) from None


def load_scenario_file(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file."""
    p = Path(path)
    return scenario_from_dict(read_scenario_toml(p), source=str(p), base_dir=p.parent)


def scenario_to_dict(sc: Scenario) -> dict[str, Any]:
    """The TOML-shaped dict of a scenario (inline map); ``scenario_from_dict`` reads it back."""
    g = sc.grid

    def xy(cells: list[Cell]) -> list[list[int]]:
        return [list(g.xy(c)) for c in cells]

    base = {c for d in sc.drops for c in d.base}
    rows = ["".join("." if g.free[r * g.width + q] or (r * g.width + q) in base else "@" for q in range(g.width))
            for r in range(g.height)]
    task: dict[str, Any] = {"arrival": sc.arrival} if sc.arrival != "poisson" else {}
    task |= {
        "arrival_rate_per_s": sc.arrival_rate_per_s,
        "service_time_s": sc.service_time_s,
        "load_time_s": sc.load_time_s,
        "p": list(sc.p),
        "drop_table": [list(r) for r in sc.drop_table],
    }
    if sc.shift is not None:
        task["shift"] = {"after_tasks": sc.shift.after_tasks, "p": list(sc.shift.p)}
    out = {
        "name": sc.name,
        "description": sc.description,
        "map": {"rows": rows},
        "task": task,
        "pickups": [{"name": pk.name, "cells": xy(pk.cells), "shelf": xy(pk.shelf)} for pk in sc.pickups],
        "drops": [{"name": d.name, "base": xy(d.base), "bay": xy(d.bay), **({"queue": xy(d.queue)} if d.queue else {})}
                  for d in sc.drops],
        "groups": [{"name": gr.name, "parking": xy(gr.parking)} for gr in sc.groups],
    }
    if sc.hold != "at_pickup":
        out["stations"] = {"hold": sc.hold}
    for key, table in (("execution", _ex.execution_to_dict(sc.execution)),
                       ("faults", _ex.faults_to_dict(sc.faults, g.width)),
                       ("kinematics", _ex.kinematics_to_dict(sc.execution.kinematics))):
        if table:  # only when set, so a perfect-world scenario's TOML is as before
            out[key] = table
    return out


def scenario_to_toml(sc: Scenario) -> str:
    """A scenario as TOML text that ``load_scenario_file`` reads back."""
    import tomli_w

    return tomli_w.dumps(scenario_to_dict(sc))
