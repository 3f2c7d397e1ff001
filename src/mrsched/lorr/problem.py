"""Reading a LoRR 2024 problem: the problem JSON and the map, agents and tasks files it names.

Cells are linearised as the start kit does: ``cell = row * width + col``. Bad input raises ``InputError`` naming
the file, the field or line, and the value.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mrsched.errors import InputError

SUPPORTED_VERSION = "2024 LoRR"
FREE_SYMBOLS = frozenset(".ES")  # '@' and 'T' are obstacles; 'E' (emitter) and 'S' (service) are traversable
OBSTACLE_SYMBOLS = frozenset("@T")


@dataclass(frozen=True)
class Problem:
    """One LoRR problem: the grid, the robots' start cells and the task list (errand cells in order)."""

    name: str
    rows: int
    cols: int
    passable: np.ndarray  # bool, one per cell (row-major)
    starts: tuple[int, ...]  # start cell of each robot (all start facing east)
    tasks: tuple[tuple[int, ...], ...]  # errand cells of each task line, in order
    team_size: int
    reveal: float  # numTasksReveal: the pool holds int(reveal * team_size) open tasks
    version: str

    @property
    def pool_size(self) -> int:
        """How many tasks are kept revealed and unfinished at once (the kit truncates reveal × team size)."""
        return max(1, int(self.reveal * self.team_size))

    def errands(self, task_id: int) -> tuple[int, ...]:
        """Errand cells of task ``task_id``: task ids run on past the file's end, wrapping round it."""
        return self.tasks[task_id % len(self.tasks)]

    def row_col(self, cell: int) -> tuple[int, int]:
        return divmod(int(cell), self.cols)


def _lines(path: Path) -> list[tuple[int, str]]:
    """(line number, text) of the non-blank lines that are not ``#`` comments."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read it ({e.__class__.__name__})", where=str(path)) from None
    return [(k, s.strip()) for k, s in enumerate(text.splitlines(), 1) if s.strip() and not s.lstrip().startswith("#")]


def read_map(path: Path) -> tuple[int, int, np.ndarray]:
    """A MovingAI ``type octile`` map: (rows, cols, passable per cell)."""
    lines = _lines(path)
    head: dict[str, str] = {}
    k = 0
    while k < len(lines) and lines[k][1].split()[0].lower() in ("type", "height", "width"):
        parts = lines[k][1].split()
        if len(parts) != 2:
            raise InputError(f"line {lines[k][0]}: expected 'key value', got {lines[k][1]!r}", where=str(path))
        head[parts[0].lower()] = parts[1]
        k += 1
    if k >= len(lines) or lines[k][1].lower() != "map":
        raise InputError("expected the header lines 'type', 'height', 'width' then 'map'", where=str(path))
    try:
        rows, cols = int(head["height"]), int(head["width"])
    except (KeyError, ValueError):
        raise InputError(f"height and width must be integers, got {head}", where=str(path)) from None
    grid = lines[k + 1:]
    if rows <= 0 or cols <= 0 or len(grid) != rows:
        raise InputError(f"height {rows} but {len(grid)} map rows", where=str(path))
    passable = np.zeros(rows * cols, dtype=bool)
    for r, (lineno, row) in enumerate(grid):
        if len(row) != cols:
            raise InputError(f"line {lineno}: {len(row)} cells, width is {cols}", where=str(path))
        bad = set(row) - FREE_SYMBOLS - OBSTACLE_SYMBOLS
        if bad:
            raise InputError(f"line {lineno}: unknown map symbol {sorted(bad)[0]!r}", where=str(path))
        passable[r * cols:(r + 1) * cols] = [ch in FREE_SYMBOLS for ch in row]
    return rows, cols, passable


def _cells(path: Path, what: str, passable: np.ndarray, many: bool) -> list[tuple[int, ...]]:
    """The count line then one cell (or comma-separated cells when ``many``) per line, each a free cell."""
    lines = _lines(path)
    if not lines:
        raise InputError(f"empty {what} file", where=str(path))
    try:
        count = int(lines[0][1])
    except ValueError:
        raise InputError(f"line {lines[0][0]}: expected the number of {what}, got {lines[0][1]!r}",
                         where=str(path)) from None
    body = lines[1:]
    if count <= 0 or len(body) < count:
        raise InputError(f"says {count} {what} but has {len(body)} lines", where=str(path))
    out = []
    for lineno, text in body[:count]:
        parts = text.split(",") if many else [text]
        try:
            cells = tuple(int(p) for p in parts)
        except ValueError:
            raise InputError(f"line {lineno}: expected integer cells, got {text!r}", where=str(path)) from None
        for c in cells:
            if not 0 <= c < passable.size or not passable[c]:
                raise InputError(f"line {lineno}: cell {c} is outside the map or an obstacle", where=str(path))
        out.append(cells)
    return out


def _field(data: dict, key: str, kind, path: Path):
    if key not in data:
        raise InputError(f"missing field {key!r}", where=str(path))
    value = data[key]
    if kind is str and not isinstance(value, str):
        raise InputError(f"{key} must be a string, got {value!r}", where=str(path))
    if kind is int and (isinstance(value, bool) or not isinstance(value, int) or value <= 0):
        raise InputError(f"{key} must be a positive integer, got {value!r}", where=str(path))
    if kind is float and (isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value)
                          or value <= 0):
        raise InputError(f"{key} must be a positive number, got {value!r}", where=str(path))
    return value


def read_problem(path: str | Path) -> Problem:
    """Read a LoRR 2024 problem JSON (``mapFile``, ``agentFile``, ``taskFile``, ``teamSize``, ``numTasksReveal``)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise InputError(f"cannot read it ({e.__class__.__name__})", where=str(path)) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"not JSON ({e})", where=str(path)) from None
    if not isinstance(data, dict):
        raise InputError("expected a JSON object", where=str(path))
    version = str(data.get("version", SUPPORTED_VERSION))
    if not version.startswith("2024"):
        raise InputError(f"version {version!r} is not supported (only {SUPPORTED_VERSION!r})", where=str(path))
    base = path.parent
    rows, cols, passable = read_map(base / _field(data, "mapFile", str, path))
    team = _field(data, "teamSize", int, path)
    reveal = float(_field(data, "numTasksReveal", float, path)) if "numTasksReveal" in data else 1.0
    agent_file = data.get("agentFile", data.get("robotFile"))
    if not isinstance(agent_file, str):
        raise InputError("missing field 'agentFile'", where=str(path))
    starts = [c[0] for c in _cells(base / agent_file, "agents", passable, many=False)]
    if len(starts) < team:
        raise InputError(f"teamSize {team} but the agents file has {len(starts)} start cells", where=str(path))
    starts = starts[:team]
    if len(set(starts)) != len(starts):
        raise InputError("two robots share a start cell", where=agent_file)
    tasks = _cells(base / _field(data, "taskFile", str, path), "tasks", passable, many=True)
    return Problem(name=path.stem, rows=rows, cols=cols, passable=passable, starts=tuple(starts),
                   tasks=tuple(tasks), team_size=team, reveal=reveal, version=version)
