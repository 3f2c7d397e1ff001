"""A scenario as readable TOML: ``[x, y]`` pairs kept compact on one line, and a comment on every field.

``scenario export`` writes this as the starting point of a user's own warehouse, so it explains itself; the
file reads back with ``load_scenario_file`` to the same scenario. Fields without an entry in ``COMMENTS`` (a
table added later) are written all the same, just without a comment.
"""

from __future__ import annotations

import json
from typing import Any

#: One short comment per field, by dotted path (``pickups.cells`` for every ``[[pickups]]`` table).
COMMENTS: dict[str, str] = {
    "name": "shown in summaries and tables",
    "description": "free text",
    "map": "'.' free floor, '@' wall or shelf; one string per row, top row first",
    "map.rows": "inline map; or file = \"x.map\" for a MovingAI map next to this file",
    "map.file": "a MovingAI .map, relative to this file",
    "task": "the task stream (docs/design.md §2)",
    "task.arrival": "\"poisson\" (at arrival_rate_per_s) | \"closed\" (a new task each time one is done)",
    "task.arrival_rate_per_s": "Poisson arrivals, tasks per second",
    "task.service_time_s": "the fixed-base robot's transfer, whole seconds (non-preemptive)",
    "task.load_time_s": "loading at the pickup point, whole seconds",
    "task.p": "probability of each pickup point P1.. (sums to 1)",
    "task.drop_table": "row i: probability of each drop point for a load from P_i (Table I); rows sum to 1",
    "task.shift": "optional: the demand changes part-way through the run",
    "task.shift.after_tasks": "from this task index on ...",
    "task.shift.p": "... pickup points are drawn with these probabilities",
    "pickups": "pickup points, in group order: group Ψ_i carries the loads of P_i",
    "pickups.name": "the pickup point's name",
    "pickups.cells": "loading cells [x, y], at least one per robot of the group",
    "pickups.shelf": "cells drawn as the station (walls), for show only",
    "drops": "drop points, each with a fixed-base robot",
    "drops.name": "the drop point's name",
    "drops.base": "the fixed-base robot's cells [x, y] (made obstacles)",
    "drops.bay": "waiting-bay cells [x, y] in the robot's reach; robots are served where they wait",
    "groups": "robot groups, one per pickup point",
    "groups.name": "the group's name",
    "groups.parking": "one parking cell [x, y] per robot: the group's size",
    "execution": "how moves and times vary (off when absent)",
    "execution.delay_prob": "per robot and step, a move fails and the robot stays",
    "execution.transfer_time": "fixed | fixed(s) | uniform(lo, hi) | lognormal(mean, sd), whole seconds",
    "execution.load_time": "the same; \"fixed\" = task.load_time_s",
    "execution.planning_latency_s_per_kexp": "re-planned robots hold expansions/1000 × this many seconds",
    "execution.replan_delay_s": "coordinated plans: re-plan once a robot is this far behind (0: never)",
    "execution.model": "how robots drive: \"grid\" (a cell a second) | \"kinematic\" (docs/kinematics.md)",
    "faults": "breakdowns (off when absent)",
    "faults.robot_mtbf_s": "exponential time between breakdowns, per mobile robot",
    "faults.robot_mttr_s": "exponential time to repair a mobile robot",
    "faults.drop_mtbf_s": "the same for each fixed-base robot",
    "faults.drop_mttr_s": "exponential time to repair a fixed-base robot",
    "faults.carried_load": "a broken robot's load waits for the repair (\"wait\") or is handed over",
    "faults.events": "scheduled faults",
    "faults.events.t_s": "when it starts (s)",
    "faults.events.kind": "robot | drop | cells | slow",
    "faults.events.target": "\"M3\", \"D2\" or cells [[x, y], ...]",
    "faults.events.duration_s": "how long it lasts (s)",
    "faults.events.every": "slow: one cell every this many steps",
}

_WIDTH = 116  # wrap long inline arrays near this column


def _inline(v: Any) -> str:
    """A TOML inline value: numbers, strings, booleans, arrays and inline tables on one line."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float, str)):
        return json.dumps(v, ensure_ascii=False)  # JSON numbers and strings are valid TOML
    if isinstance(v, list):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_inline(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k.isascii() else json.dumps(k)


def _field(key: str, value: Any, path: str) -> list[str]:
    """``key = value  # comment``. A long array is wrapped with several items per line (a list of strings, such
    as the map's rows, with one per line), never one number per line."""
    comment = COMMENTS.get(path)
    tail = f"  # {comment}" if comment else ""
    line = f"{_key(key)} = {_inline(value)}"
    if len(line) + len(tail) <= _WIDTH or not isinstance(value, list):
        return [line + tail]
    if len(line) <= _WIDTH and not all(isinstance(x, str) for x in value):
        return ([f"# {comment}"] if comment else []) + [line]
    out = [f"{_key(key)} = [{tail}"]
    per_line = all(isinstance(x, str) for x in value)
    cur = " "
    for item in value:
        piece = f" {_inline(item)},"
        if cur.strip() and (per_line or len(cur) + len(piece) > _WIDTH):
            out.append(cur)
            cur = " "
        cur += piece
    if cur.strip():
        out.append(cur)
    return [*out, "]"]


def _is_inline(v: dict) -> bool:
    """A table of ``[x, y]`` pairs (a rectangle's ``{from, to}``) stays inline; other tables get a header."""
    return bool(v) and all(isinstance(x, list) and len(x) == 2 and all(isinstance(i, int) for i in x)
                           for x in v.values())


def _is_array_of_tables(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _emit(table: dict[str, Any], path: list[str], comments: bool = True) -> list[str]:
    """A table's own fields, then its sub-tables ``[a.b]`` and arrays of tables ``[[a.b]]``, recursively.

    In an array of tables only the first table's fields are commented: the others have the same fields.
    """
    dotted = ".".join(path) if comments else "\0"
    lines: list[str] = []
    subs, arrays = [], []
    for k, v in table.items():
        if isinstance(v, dict) and not _is_inline(v):
            subs.append((k, v))
        elif _is_array_of_tables(v):
            arrays.append((k, v))
        else:
            lines += _field(k, v, f"{dotted}.{k}" if dotted else k)
    for k, v in subs:
        sub = [*path, k]
        name = ".".join(map(_key, sub))
        comment = COMMENTS.get(".".join(sub))
        lines += ["", f"[{name}]" + (f"  # {comment}" if comment else "")] + _emit(v, sub, comments)
    for k, items in arrays:
        sub = [*path, k]
        name = ".".join(map(_key, sub))
        comment = COMMENTS.get(".".join(sub))
        if comment:
            lines += ["", f"# [[{name}]]: {comment}"]
        for i, item in enumerate(items):
            lines += ["", f"[[{name}]]"] + _emit(item, sub, comments and i == 0)
    return lines


def dict_to_toml(data: dict[str, Any], head: list[str] | None = None) -> str:
    """TOML text of a scenario's TOML-shaped dict (``scenario_to_dict``), commented from ``COMMENTS``."""
    return "\n".join([*(head or []), *_emit(data, [])]) + "\n"


def scenario_to_toml_text(sc) -> str:
    """A scenario as commented TOML that ``load_scenario_file`` reads back to the same scenario."""
    from mrsched.world.scenario import scenario_to_dict

    head = [f"# Scenario {sc.name!r} for mrsched (docs/scenarios.md). Coordinates are [x, y] = [column, row],",
            "# origin top-left. Edit it, then check it with: mrsched scenario check FILE.toml", ""]
    return dict_to_toml(scenario_to_dict(sc), head)
