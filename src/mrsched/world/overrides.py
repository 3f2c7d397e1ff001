"""Scenario fields from the command line: ``--set task.arrival_rate_per_s=0.02`` and ``--sweep KEY=V1,V2``.

An override names a field by its TOML path (``task.load_time_s``, ``drops[0].bay`` or ``drops.0.bay``) and
gives a TOML value (``0.02``, ``true``, ``[[1, 2]]``; anything that is not TOML is taken as a string). It is
applied to the scenario's TOML-shaped dict — a built-in scenario is turned into one first — and the result
goes through the same parsing and validation as a file, so an unknown key, a wrong type or a value out of
range is refused with one line naming the ``--set`` that caused it.
"""

from __future__ import annotations

import copy
import datetime as _dt
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mrsched.errors import InputError

_SEGMENT = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*|\d+")
_EXAMPLE = "e.g. task.arrival_rate_per_s=0.02"


def split_path(key: str, where: str = "--set") -> list[str | int]:
    """``"drops[0].bay"`` or ``"drops.0.bay"`` → ``["drops", 0, "bay"]``; InputError for a malformed path."""
    parts: list[str | int] = []
    text = key.strip().replace("[", ".").replace("]", "")
    for seg in text.split("."):
        if not _SEGMENT.fullmatch(seg):
            raise InputError(f"bad field path {key!r}; use TOML names joined by dots, {_EXAMPLE}", where=where)
        parts.append(int(seg) if seg.isdigit() else seg)
    if isinstance(parts[0], int):
        raise InputError(f"bad field path {key!r}: it must start with a name", where=where)
    return parts


def path_text(parts: list[str | int]) -> str:
    """The canonical spelling of a path, as error messages use it: ``drops[0].bay``."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def parse_value(raw: str) -> Any:
    """A TOML value (``0.02``, ``5``, ``true``, ``[0.2, 0.8]``, ``"text"``); anything else is the bare string."""
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw
    if isinstance(value, (_dt.date, _dt.time, _dt.datetime)):
        return raw
    return value


def parse_assignment(text: str, flag: str = "--set") -> tuple[str, Any]:
    """``"task.load_time_s=10"`` → ``("task.load_time_s", 10)``, the path in canonical spelling."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise InputError(f"expected KEY=VALUE, {_EXAMPLE}", where=f"{flag} {text}")
    if not raw.strip():
        raise InputError("no value after '='", where=f"{flag} {text}")
    return path_text(split_path(key, f"{flag} {text}")), parse_value(raw)


def parse_sets(texts: list[str] | None) -> dict[str, Any]:
    """Repeated ``--set`` options → an ordered dict of path → value (a later ``--set`` of a key wins)."""
    out: dict[str, Any] = {}
    for text in texts or []:
        key, value = parse_assignment(text)
        out.pop(key, None)
        out[key] = value
    return out


def _split_top(text: str) -> list[str]:
    """Split at commas that are outside brackets and quotes (``[1, 2],[3, 4]`` → two values)."""
    items, depth, quote, cur = [], 0, "", ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(cur)
            cur = ""
            continue
        cur += ch
    items.append(cur)
    return items


def parse_sweep(text: str) -> tuple[str, list[Any]]:
    """``"execution.delay_prob=0,0.05,0.1"`` → ``("execution.delay_prob", [0, 0.05, 0.1])``."""
    key, sep, raw = text.partition("=")
    where = f"--sweep {text}"
    if not sep or not key.strip():
        raise InputError("expected KEY=V1,V2,..., e.g. task.arrival_rate_per_s=0.02,0.03", where=where)
    pieces = [p.strip() for p in _split_top(raw)]
    if not any(pieces) or any(not p for p in pieces):
        raise InputError("empty value in the list", where=where)
    values: list[Any] = []
    for v in map(parse_value, pieces):
        if v in values:
            raise InputError(f"value {format_value(v)} given twice", where=where)
        values.append(v)
    return path_text(split_path(key, where)), values


def format_value(value: Any) -> str:
    """A value as it would be typed after ``=`` (strings bare, everything else as JSON/TOML)."""
    import json

    return value if isinstance(value, str) else json.dumps(value)


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of the TOML-shaped ``data`` with each path set; missing tables on the way are created.

    Only the structure is checked here (a path through a value that is not a table, an index past the end);
    whether the key is known and the value fits is left to the scenario parser, the single place that knows.
    """
    out = copy.deepcopy(dict(data))
    for key, value in overrides.items():
        where = f"--set {key}={format_value(value)}"
        parts = split_path(key, where)
        node: Any = out
        for depth, part in enumerate(parts[:-1]):
            node = _step(node, part, parts[: depth + 1], where, create=isinstance(parts[depth + 1], str))
        last = parts[-1]
        if isinstance(last, int):
            _index(node, last, parts, where)
            node[last] = value
        else:
            if not isinstance(node, dict):
                raise InputError(f"{path_text(parts[:-1])} is not a table", where=where)
            old = node.get(last)
            # A string field given something TOML reads as another type (name=123) keeps the text typed.
            node[last] = str(format_value(value)) if isinstance(old, str) and not isinstance(value, str) else value
    return out


def _index(node: Any, i: int, parts: list[str | int], where: str) -> None:
    here = path_text(parts[:-1]) if len(parts) > 1 else ""
    if not isinstance(node, list):
        raise InputError(f"{here} is not a list, so [{i}] does not exist", where=where)
    if i >= len(node):
        raise InputError(f"{here} has {len(node)} entries (indices 0–{len(node) - 1})", where=where)


def _step(node: Any, part: str | int, prefix: list[str | int], where: str, *, create: bool) -> Any:
    if isinstance(part, int):
        _index(node, part, prefix, where)
        return node[part]
    if not isinstance(node, dict):
        raise InputError(f"{path_text(prefix[:-1])} is not a table", where=where)
    if part not in node and create:
        node[part] = {}
    if part not in node:
        node[part] = []
    nxt = node[part]
    if isinstance(nxt, dict | list):
        return nxt
    raise InputError(f"{path_text(prefix)} is a value, not a table", where=where)


def scenario_dict(name_or_path: str) -> tuple[dict[str, Any], str, Path | None]:
    """The TOML-shaped dict of a built-in scenario or a scenario file, with its source label and base dir."""
    from mrsched.world.builtin import BUILTIN, unknown_scenario
    from mrsched.world.scenario import read_scenario_toml, scenario_to_dict

    if name_or_path in BUILTIN:
        return scenario_to_dict(BUILTIN[name_or_path]()), name_or_path, None
    if name_or_path.endswith(".toml"):
        p = Path(name_or_path)
        return read_scenario_toml(p), str(p), p.parent
    raise unknown_scenario(name_or_path)


def _error_field(e: InputError, source: str) -> str | None:
    """The dotted field an error from the scenario parser is about (``task.load_time_s``), if it says."""
    field = getattr(e, "field", None)
    if field:
        return str(field)
    where = e.where or ""
    if not where.startswith(f"{source}: "):
        return None
    rest = where[len(source) + 2:].split(" ")[0].strip("[]")
    return rest or None


def _related(field: str, key: str) -> bool:
    return field == key or any(a.startswith(b + s) for a, b in ((field, key), (key, field)) for s in ".[")


def scenario_with_overrides(name_or_path: str, overrides: Mapping[str, Any]):
    """The scenario ``name_or_path`` with ``overrides`` applied and validated (InputError names the ``--set``)."""
    from mrsched.world.scenario import scenario_from_dict

    data, source, base_dir = scenario_dict(name_or_path)
    changed = apply_overrides(data, overrides)
    try:
        return scenario_from_dict(changed, source=source, base_dir=base_dir)
    except InputError as e:
        field = _error_field(e, source)
        if field is not None:
            for key, value in reversed(list(overrides.items())):
                if _related(field, key):
                    msg = str(e)[len(e.where) + 2:] if e.where else str(e)
                    raise InputError(msg, where=f"--set {key}={format_value(value)}") from None
        raise
