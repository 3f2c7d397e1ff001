"""Strict readers of a saved run's records: run.json and commands.json (docs/faults.md, "Replay").

A replay is only as trustworthy as its records, so they are checked as strictly as a scenario file: bytes that are
not UTF-8, JSON that is truncated or nested past :data:`MAX_DEPTH`, a field of the wrong type or out of range, an
unknown field, version or command kind are each refused with one :class:`~mrsched.errors.InputError` naming the
file, the field and the value. Nothing here allocates in proportion to a number read from the file.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from mrsched.errors import InputError

#: The largest ``--tasks`` a run (and a run record) may ask for: memory grows with the number of tasks.
MAX_TASKS = 100_000
#: The largest seed (NumPy's SeedSequence takes any non-negative int; 2**63 keeps it a C long everywhere).
MAX_SEED = 2**63 - 1
#: Deepest nesting of a record (a run.json is 4 levels deep; overrides may hold small tables).
MAX_DEPTH = 32
#: Largest record file read (a long supervised run logs some thousands of commands).
MAX_BYTES = 64 * 1024 * 1024
RUN_JSON_VERSIONS = (1,)

#: run.json: field -> (required, kind). Kinds are checked by :func:`_check_kind`.
RUN_FIELDS: dict[str, tuple[bool, str]] = {
    "version": (True, "version"),
    "mrsched": (False, "str"),
    "scenario": (True, "str"),
    "overrides": (True, "object"),
    "planner": (True, "str"),
    "scheduler": (True, "str"),
    "options": (True, "options"),
    "allocator": (False, "str"),
    "tasks": (True, "tasks"),
    "seed": (True, "seed"),
    "command": (False, "str"),
    "supervised": (False, "bool"),
    "replay_of": (False, "str"),
    "stopped_at_s": (False, "time"),
    "complete": (False, "bool"),
}

#: commands.json: the fields every command may carry, then each kind's own (required ones first, then optional).
COMMON_FIELDS = {"t": "time", "wall": "time", "what": "str", "who": "str"}
COMMAND_FIELDS: dict[str, tuple[dict[str, str], dict[str, str]]] = {
    "pause": ({}, {}),
    "resume": ({}, {}),
    "speed": ({"speed": "number"}, {}),
    "pin": ({"drop": "drop", "robot": "robot"}, {}),
    "order": ({"drop": "drop", "kappa": "groups"}, {"services": "count?"}),
    "clear": ({}, {"drop": "drop?"}),
    "break_robot": ({"target": "robot"}, {"reallocated": "list"}),
    "repair_robot": ({"target": "robot"}, {"reallocated": "list"}),
    "close_drop": ({"target": "drop"}, {"reallocated": "list"}),
    "open_drop": ({"target": "drop"}, {"reallocated": "list"}),
    "block_cells": ({"target": "cells"}, {"reallocated": "list"}),
    "unblock_cells": ({"target": "cells"}, {"reallocated": "list"}),
    "move_task": ({"task": "task", "robot": "robot"}, {"from": "int"}),
    "assign": ({"task": "task", "robot": "robot"}, {"from": "int"}),
    "hold_arrivals": ({"seconds": "number"}, {}),
}


def read_json_file(path: Path, what: str, allow_nan: bool = False) -> Any:
    """The JSON value in ``path``; one InputError for a missing, huge, non-UTF-8, truncated or too-deep file
    (and for NaN or Infinity, which are not JSON, unless ``allow_nan``: mrsched's own results may hold NaN)."""
    where = str(path)
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as e:
        raise InputError(f"cannot read {what}: {e.strerror}", where=where) from None
    if len(raw) > MAX_BYTES:
        raise InputError(f"{what} is larger than {MAX_BYTES // 2**20} MiB", where=where)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(f"{what} is not UTF-8 text (byte {e.start})", where=where) from None
    depth = _depth_of(text)
    if depth > MAX_DEPTH:
        raise InputError(f"{what} is nested {depth} levels deep (at most {MAX_DEPTH})", where=where)

    def constant(name: str) -> Any:
        raise ValueError(f"{name} is not a JSON number")

    try:
        return json.loads(text) if allow_nan else json.loads(text, parse_constant=constant)
    except json.JSONDecodeError as e:
        raise InputError(f"{what} is not valid JSON: {e.msg} (line {e.lineno}, column {e.colno})",
                         where=where) from None
    except (ValueError, RecursionError) as e:
        raise InputError(f"{what} is not valid JSON: {e}", where=where) from None


def _depth_of(text: str) -> int:
    """The deepest bracket nesting of JSON text, outside strings (so json.loads never recurses past it)."""
    depth = deepest = 0
    in_str = esc = False
    for ch in text:
        if in_str:
            if esc:
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > MAX_DEPTH:
                    return deepest
        elif ch in "]}":
            depth -= 1
    return deepest


def _int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _plain(v: Any) -> bool:
    """A scalar an option may hold: a string, number, boolean or null."""
    return isinstance(v, str | int | float | bool) or v is None


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _check_kind(kind: str, v: Any, where: str, limits: dict[str, int]) -> None:
    """Raise InputError unless ``v`` is a value of ``kind`` (``x?`` also takes null) within ``limits``."""
    if kind.endswith("?"):
        if v is None:
            return
        kind = kind[:-1]
    bad: str | None = None
    if kind == "str":
        bad = None if isinstance(v, str) and len(v) <= 10_000 else "a string"
    elif kind == "bool":
        bad = None if isinstance(v, bool) else "true or false"
    elif kind == "object":
        bad = None if isinstance(v, dict) else "an object"
    elif kind == "list":
        bad = None if isinstance(v, list) else "a list"
    elif kind == "number":
        bad = None if _number(v) else "a finite number"
    elif kind == "time":
        bad = None if _number(v) and v >= 0 else "a non-negative number of seconds"
    elif kind == "int":
        bad = None if _int(v) else "an integer"
    elif kind == "count":
        bad = None if _int(v) and v >= 0 else "a non-negative integer"
    elif kind == "version":
        known = ", ".join(map(str, RUN_JSON_VERSIONS))
        bad = None if _int(v) and v in RUN_JSON_VERSIONS else f"a known version ({known})"
    elif kind == "tasks":
        bad = None if _int(v) and 1 <= v <= MAX_TASKS else f"an integer in [1, {MAX_TASKS}]"
    elif kind == "seed":
        bad = None if _int(v) and 0 <= v <= MAX_SEED else "a non-negative integer"
    elif kind == "options":
        if not isinstance(v, dict) or set(v) - {"planner", "scheduler"}:
            bad = "an object with 'planner' and 'scheduler' objects"
        else:
            for part in ("planner", "scheduler"):
                opts = v.get(part, {})
                if not isinstance(opts, dict) or not all(_plain(x) or (isinstance(x, list) and len(x) <= 1000
                                                                       and all(_plain(y) for y in x))
                                                         for x in opts.values()):
                    raise InputError(f"must be an object of plain values, got {_show(opts)}",
                                     where=f"{where}.{part}")
    elif kind in ("robot", "drop", "task"):
        n = limits.get(kind)
        if not _int(v) or v < 0 or (n is not None and v >= n):
            bad = f"a {kind} index in [0, {n})" if n is not None else f"a {kind} index"
    elif kind == "groups":
        n = limits.get("group")
        if not isinstance(v, list) or len(v) > 10_000 or not all(
                _int(g) and g >= 0 and (n is None or g < n) for g in v):
            bad = f"a list of group indices in [0, {n})" if n is not None else "a list of group indices"
    elif kind == "cells":
        w, h = limits.get("width"), limits.get("height")
        if not isinstance(v, list) or not v or len(v) > 100_000 or not all(
                isinstance(c, list) and len(c) == 2 and all(_int(i) for i in c)
                and (w is None or 0 <= c[0] < w) and (h is None or 0 <= c[1] < h) for c in v):
            bad = f"a non-empty list of [x, y] cells on the {w}×{h} map" if w else "a non-empty list of [x, y] cells"
    else:  # pragma: no cover - a kind named above but not handled is a bug here
        raise AssertionError(kind)
    if bad is not None:
        raise InputError(f"must be {bad}, got {_show(v)}", where=where)


def _show(v: Any) -> str:
    """A value as it reads in JSON, cut short: an error message stays one short line."""
    try:
        s = json.dumps(v, ensure_ascii=False)
    except (TypeError, ValueError, RecursionError):
        s = repr(v)
    s = s.replace("\n", " ").replace("\r", " ")
    return s if len(s) <= 60 else s[:57] + "..."


def check_run_record(rec: Any, source: str) -> dict[str, Any]:
    """``rec`` (run.json's value) if every field is known, of its type and in range; InputError otherwise."""
    if not isinstance(rec, dict):
        raise InputError(f"expected a JSON object, got {_show(rec)}", where=source)
    unknown = sorted(set(rec) - set(RUN_FIELDS))
    if unknown:
        raise InputError(f"unknown field {unknown[0]!r} (known: {', '.join(RUN_FIELDS)})", where=source)
    for key, (required, kind) in RUN_FIELDS.items():
        if key not in rec:
            if required:
                raise InputError(f"missing field {key!r}", where=source)
            continue
        _check_kind(kind, rec[key], f"{source}: {key}", {})
    return rec


def read_run_json(path: Path) -> dict[str, Any]:
    """run.json, read and checked (:func:`check_run_record`)."""
    return check_run_record(read_json_file(Path(path), "run.json"), str(path))


def check_commands(cmds: Any, source: str, *, robots: int | None = None, drops: int | None = None,
                   groups: int | None = None, tasks: int | None = None, width: int | None = None,
                   height: int | None = None) -> list[dict[str, Any]]:
    """``cmds`` (commands.json's value) if it is a list of known commands, each field of its type and every index
    within the run's robots, drop points, groups, tasks and map; InputError naming the first that is not."""
    if not isinstance(cmds, list):
        raise InputError(f"expected a list of commands, got {_show(cmds)}", where=source)
    limits = {k: v for k, v in (("robot", robots), ("drop", drops), ("group", groups), ("task", tasks),
                                ("width", width), ("height", height)) if v is not None}
    for i, cmd in enumerate(cmds):
        here = f"{source}: command {i}"
        if not isinstance(cmd, dict):
            raise InputError(f"expected an object, got {_show(cmd)}", where=here)
        what = cmd.get("what")
        if not isinstance(what, str) or what not in COMMAND_FIELDS:
            raise InputError(f"unknown command kind {_show(what)} (known: {', '.join(COMMAND_FIELDS)})", where=here)
        if "t" not in cmd:
            raise InputError("missing field 't'", where=here)
        required, optional = COMMAND_FIELDS[what]
        allowed = {**COMMON_FIELDS, **required, **optional}
        unknown = sorted(set(cmd) - set(allowed))
        if unknown:
            raise InputError(f"unknown field {unknown[0]!r} for {what!r} (known: {', '.join(allowed)})", where=here)
        for key, kind in allowed.items():
            if key not in cmd:
                if key in required:
                    raise InputError(f"missing field {key!r} for {what!r}", where=here)
                continue
            _check_kind(kind, cmd[key], f"{here}.{key}", limits)
    return cmds


def read_commands_json(path: Path, **limits: int | None) -> list[dict[str, Any]]:
    """commands.json, read and checked (:func:`check_commands`) against the run's sizes in ``limits``."""
    return check_commands(read_json_file(Path(path), "commands.json"), str(path), **limits)


def check_replay(run_dir: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """run.json and commands.json of a saved run, both checked, the commands against the run's own scenario
    (robot, drop point, group and task indices, map cells). What ``mrsched run --replay`` reads before it runs."""
    from mrsched.world.builtin import load_scenario

    run_dir = Path(run_dir)
    rec = read_run_json(run_dir / "run.json")
    sc = load_scenario(rec["scenario"], rec["overrides"])
    path = run_dir / "commands.json"
    if not path.exists():
        return rec, []
    cmds = read_commands_json(path, robots=sc.n_robots, drops=len(sc.drops), groups=len(sc.groups),
                              tasks=rec["tasks"], width=sc.grid.width, height=sc.grid.height)
    return rec, cmds
