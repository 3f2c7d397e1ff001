"""Readers and writers for the MovingAI benchmark formats (``.map`` and ``.scen``).

Format: https://movingai.com/benchmarks/formats.html. ``.`` ``G`` ``S`` are passable; ``@ O T W`` are not.
The scenario's optimal-length column is an 8-connected distance and is not used as a 4-connected optimum.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from mrsched.errors import InputError
from mrsched.types import Cell
from mrsched.world.grid import Grid

BLOCKED = "@OTW"
PASSABLE = ".GS"


def parse_map(text: str, source: str = "<map>") -> Grid:
    """Parse the text of a MovingAI ``.map`` file; raises ``InputError`` naming what is malformed."""
    lines = text.splitlines()
    header: dict[str, str] = {}
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        i += 1
        if not line:
            continue
        if line == "map":
            break
        parts = line.split()
        if len(parts) != 2:
            raise InputError(f"malformed header line {line!r}", where=f"{source}:{i}")
        header[parts[0]] = parts[1]
    else:
        raise InputError("missing 'map' line", where=source)
    try:
        height, width = int(header["height"]), int(header["width"])
    except KeyError as e:
        raise InputError(f"missing header field {e.args[0]!r}", where=source) from None
    except ValueError:
        raise InputError("height/width must be integers", where=source) from None
    if height <= 0 or width <= 0:
        raise InputError(f"height/width must be positive, got {height}x{width}", where=source)
    rows = [ln.rstrip("\r\n") for ln in lines[i : i + height]]
    if len(rows) != height:
        raise InputError(f"expected {height} rows, found {len(rows)}", where=source)
    for r, row in enumerate(rows):
        if len(row) != width:
            raise InputError(f"row {r} has {len(row)} cells, expected {width}", where=f"{source}:{i + r + 1}")
        bad = set(row) - set(BLOCKED) - set(PASSABLE)
        if bad:
            raise InputError(f"row {r} has unknown cell characters {sorted(bad)}", where=f"{source}:{i + r + 1}")
    return Grid.from_lines(rows, blocked=BLOCKED)


def read_map(path: str | Path) -> Grid:
    """Read a MovingAI ``.map`` file."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise InputError(f"cannot read map: {e.strerror}", where=str(p)) from None
    return parse_map(text, source=str(p))


@dataclass(frozen=True)
class ScenarioEntry:
    """One agent of a ``.scen`` file: start and goal cells (and the file's own 8-connected length)."""

    start: Cell
    goal: Cell
    octile_length: float


def read_scen(path: str | Path, grid: Grid, agents: int | None = None) -> list[ScenarioEntry]:
    """Read the first ``agents`` rows of a MovingAI ``.scen`` file (all rows if ``None``)."""
    p = Path(path)
    if agents is not None and agents < 1:
        raise InputError(f"the number of agents must be at least 1, got {agents}", where=str(p))
    try:
        lines = p.read_text().splitlines()
    except OSError as e:
        raise InputError(f"cannot read scenario: {e.strerror}", where=str(p)) from None
    out: list[ScenarioEntry] = []
    for n, line in enumerate(lines, start=1):
        if not line.strip() or line.startswith("version"):
            continue
        parts = line.split("\t") if "\t" in line else line.split()
        if len(parts) < 9:
            raise InputError(f"expected 9 fields, found {len(parts)}", where=f"{p}:{n}")
        try:
            mw, mh = int(parts[2]), int(parts[3])
            sx, sy, gx, gy = (int(v) for v in parts[4:8])
            length = float(parts[8])
        except ValueError:
            raise InputError("non-numeric field", where=f"{p}:{n}") from None
        if (mw, mh) != (grid.width, grid.height):
            raise InputError(f"scenario is for a {mw}x{mh} map, map is {grid.width}x{grid.height}", where=f"{p}:{n}")
        for x, y, what in ((sx, sy, "start"), (gx, gy, "goal")):
            if not grid.in_bounds(y, x) or not grid.free[grid.cell(y, x)]:
                raise InputError(f"{what} ({x},{y}) is not a free cell", where=f"{p}:{n}")
        out.append(ScenarioEntry(grid.cell(sy, sx), grid.cell(gy, gx), length))
        if agents is not None and len(out) >= agents:
            break
    if agents is not None and len(out) < agents:
        raise InputError(f"asked for {agents} agents, file has {len(out)}", where=str(p))
    return out


def format_paths(grid: Grid, paths: list[list[Cell]]) -> str:
    """Solution text ``t:(x,y),(x,y),...`` (one line per time step, agents in order) for MAPF visualisers.

    Agents that have arrived stay at their last cell, so every line lists every agent.
    """
    horizon = max((len(p) for p in paths), default=0)
    lines = []
    for t in range(horizon):
        cells = (p[min(t, len(p) - 1)] for p in paths)
        lines.append(f"{t}:" + "".join(f"({x},{y})," for x, y in (grid.xy(c) for c in cells)))
    return "\n".join(lines) + "\n"


DATA_ENV = "MRSCHED_MOVINGAI"  # where the benchmarks look for the MovingAI maps and scenario files


def movingai_dir(given: Path | None, maps: list[str], scens: list[int]) -> Path:
    """The MovingAI directory (``given``, else ``$MRSCHED_MOVINGAI``) holding every ``.map`` and ``-random-N.scen``
    a benchmark needs; ``InputError`` naming the first thing missing."""
    if given is None:
        env = os.environ.get(DATA_ENV)
        if not env:
            raise InputError(f"no MovingAI data directory: pass --data DIR or set {DATA_ENV}")
        given = Path(env)
    need = [given / f"{m}.map" for m in maps] + [given / f"{m}-random-{s}.scen" for m in maps for s in scens]
    missing = [q for q in need if not q.is_file()]
    if missing:
        raise InputError(f"{missing[0]}: no such file (MovingAI data directory {given})")
    return given
