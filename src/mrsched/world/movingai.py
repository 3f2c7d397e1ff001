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
HEADER_FIELDS = ("type", "height", "width")
MAX_BYTES = 256 * 1024 * 1024  # the largest MovingAI file read (the biggest public maps are a few MB)


def _short(s: str) -> str:
    """A piece of a file as it reads in an error message: quoted, escaped, cut short (one line)."""
    r = repr(s)
    return r if len(r) <= 40 else r[:37] + "..."


def _read_text(p: Path, what: str) -> str:
    """The file's text; InputError if it cannot be read, is too large or is not UTF-8."""
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as e:
        raise InputError(f"cannot read {what}: {e.strerror}", where=str(p)) from None
    if len(raw) > MAX_BYTES:
        raise InputError(f"{what} file is larger than {MAX_BYTES // 2**20} MiB", where=str(p))
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(f"{what} file is not UTF-8 text (byte {e.start})", where=str(p)) from None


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
            raise InputError(f"malformed header line {_short(line)}", where=f"{source}:{i}")
        if parts[0] not in HEADER_FIELDS:
            raise InputError(f"malformed header line {_short(line)}: unknown field (a map has "
                             f"{', '.join(HEADER_FIELDS)})", where=f"{source}:{i}")
        if parts[0] in header:
            raise InputError(f"header field {parts[0]!r} given twice", where=f"{source}:{i}")
        header[parts[0]] = parts[1]
    else:
        raise InputError("missing 'map' line", where=source)
    if "type" not in header:
        raise InputError("missing header field 'type'", where=source)
    if header["type"] != "octile":
        raise InputError(f"type must be 'octile', got {_short(header['type'])}", where=source)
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
    extra = next((n for n, ln in enumerate(lines[i + height:], start=i + height + 1) if ln.strip()), None)
    if extra is not None:
        raise InputError(f"more rows than the header's height {height}", where=f"{source}:{extra}")
    for r, row in enumerate(rows):
        if len(row) != width:
            raise InputError(f"row {r} has {len(row)} cells, expected {width}", where=f"{source}:{i + r + 1}")
        bad = set(row) - set(BLOCKED) - set(PASSABLE)
        if bad:
            raise InputError(f"row {r} has unknown cell characters {_short(''.join(sorted(bad)))}",
                             where=f"{source}:{i + r + 1}")
    return Grid.from_lines(rows, blocked=BLOCKED)


def read_map(path: str | Path) -> Grid:
    """Read a MovingAI ``.map`` file."""
    p = Path(path)
    return parse_map(_read_text(p, "map"), source=str(p))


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
    lines = _read_text(p, "scenario").splitlines()
    out: list[ScenarioEntry] = []
    for n, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        if line.startswith("version"):
            if n != 1 or line.split()[1:] not in (["1"], ["1.0"]):
                raise InputError(f"expected 'version 1' as the first line, got {_short(line)}", where=f"{p}:{n}")
            continue
        parts = line.split("\t") if "\t" in line else line.split()
        if len(parts) != 9:
            raise InputError(f"expected 9 fields, found {len(parts)}", where=f"{p}:{n}")
        try:
            int(parts[0])
            mw, mh = int(parts[2]), int(parts[3])
            sx, sy, gx, gy = (int(v) for v in parts[4:8])
            length = float(parts[8])
        except ValueError:
            raise InputError("non-numeric field", where=f"{p}:{n}") from None
        if not (length >= 0 and length != float("inf")):
            raise InputError(f"optimal length must be a non-negative number, got {_short(parts[8])}",
                             where=f"{p}:{n}")
        if (mw, mh) != (grid.width, grid.height):
            raise InputError(f"scenario is for a {mw}x{mh} map, map is {grid.width}x{grid.height}", where=f"{p}:{n}")
        for x, y, what in ((sx, sy, "start"), (gx, gy, "goal")):
            if not grid.in_bounds(y, x) or not grid.free[grid.cell(y, x)]:
                raise InputError(f"{what} ({x},{y}) is not a free cell", where=f"{p}:{n}")
        out.append(ScenarioEntry(grid.cell(sy, sx), grid.cell(gy, gx), length))
        if agents is not None and len(out) >= agents:
            break
    if not out:
        raise InputError("no agents in the scenario file", where=str(p))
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
