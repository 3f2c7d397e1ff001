"""The user study's configuration: scene geometry, hidden station reward distributions, pace, trials.

The paper (§III-C) does not publish its stations' distributions or its scene, so the defaults below are
ours (docs/study.md): a 13 × 19 grid with one wall, the base at the bottom centre, five stations at
different path distances from it, and Normal rewards whose best mean sits at a far station, so that
minimising travel and maximising reward pull in different directions — the trade-off the paper observed.
A JSON or TOML file (``mrsched serve --study-config FILE``) overrides any field.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from mrsched.errors import InputError
from mrsched.world.grid import Grid

DEFAULT_MAP = [
    "...................",
    "...................",
    "...................",
    "...................",
    "...................",
    "......@@@@@@@......",
    "...................",
    "...................",
    "...................",
    "...................",
    "...................",
    "...................",
    "...................",
]


@dataclass(frozen=True)
class Station:
    name: str
    row: int
    col: int
    mean: float
    sd: float


DEFAULT_STATIONS = (
    Station("A", 10, 6, 3.0, 1.5),
    Station("B", 7, 2, 4.5, 1.5),
    Station("C", 1, 9, 8.0, 1.5),
    Station("D", 3, 16, 6.5, 1.5),
    Station("E", 9, 14, 5.0, 1.5),
)


@dataclass(frozen=True)
class StudyConfig:
    """Everything the study server needs to run sessions; hidden parts never reach participants."""

    map: tuple[str, ...] = tuple(DEFAULT_MAP)
    base: tuple[int, int] = (12, 9)
    stations: tuple[Station, ...] = DEFAULT_STATIONS
    trials: int = 15
    pace: float = 2.0  # cells per second
    reward_min: float = 0.0
    reward_max: float = 10.0
    epsilon: float = 0.1  # the DARTS agent's exploration rate
    seed: int | None = None  # root seed of the reward draws; None = a fresh random seed per session
    cases: tuple[int, ...] = field(default=(1, 2, 3), init=False)

    def __post_init__(self) -> None:
        where = "study config"
        if not self.map or any(len(r) != len(self.map[0]) for r in self.map):
            raise InputError("map rows must be non-empty and of equal length", where=where)
        grid = self.grid()
        if len(self.stations) != 5:
            raise InputError(f"the study needs exactly 5 stations, got {len(self.stations)}", where=where)
        cells = [self.base] + [(s.row, s.col) for s in self.stations]
        for rc in cells:
            if not grid.in_bounds(*rc) or not grid.is_free(grid.cell(*rc)):
                raise InputError(f"cell {list(rc)} is outside the map or blocked", where=where)
        if len(set(cells)) != len(cells):
            raise InputError("base and stations must be on distinct cells", where=where)
        b = grid.cell(*self.base)
        for s in self.stations:
            if not grid.reachable(b, grid.cell(s.row, s.col)):
                raise InputError(f"station {s.name} is unreachable from the base", where=where)
            if not (s.sd >= 0):
                raise InputError(f"station {s.name}: sd must be >= 0", where=where)
        if not (self.reward_max > self.reward_min):
            raise InputError("reward_max must exceed reward_min", where=where)
        if int(self.trials) != self.trials or not 1 <= self.trials <= 1000:
            raise InputError(f"trials must be an integer in [1, 1000], got {self.trials!r}", where=where)
        if not (0 < self.pace <= 1000):
            raise InputError(f"pace must be in (0, 1000] cells/s, got {self.pace!r}", where=where)
        if not 0 <= self.epsilon <= 1:
            raise InputError(f"epsilon must be in [0, 1], got {self.epsilon!r}", where=where)

    def grid(self) -> Grid:
        return Grid.from_lines(list(self.map))

    def scene(self) -> dict[str, Any]:
        """What the participant page draws: geometry only, no distributions."""
        return {
            "map": list(self.map),
            "base": {"row": self.base[0], "col": self.base[1]},
            "stations": [
                {"index": i, "name": s.name, "row": s.row, "col": s.col} for i, s in enumerate(self.stations)
            ],
            "reward_range": [self.reward_min, self.reward_max],
        }

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["map"] = list(self.map)
        d["stations"] = [asdict(s) for s in self.stations]
        return d

    def replace(self, **kw: Any) -> StudyConfig:
        d = {k: v for k, v in self.__dict__.items() if k != "cases"}
        d.update(kw)
        return StudyConfig(**d)


_FIELDS = {"map", "base", "stations", "trials", "pace", "reward_min", "reward_max", "epsilon", "seed"}


def config_from_dict(raw: dict[str, Any], where: str = "study config") -> StudyConfig:
    """Build a config from parsed JSON/TOML, defaults for absent fields; InputError names the bad field."""
    if not isinstance(raw, dict):
        raise InputError("must be an object/table", where=where)
    unknown = set(raw) - _FIELDS
    if unknown:
        raise InputError(f"unknown field(s) {sorted(unknown)}; known: {sorted(_FIELDS)}", where=where)
    kw: dict[str, Any] = {}
    try:
        if "map" in raw:
            if not isinstance(raw["map"], list) or not all(isinstance(r, str) for r in raw["map"]):
                raise InputError("map must be a list of strings ('@' = blocked)", where=where)
            kw["map"] = tuple(raw["map"])
        if "base" in raw:
            kw["base"] = _rc(raw["base"], f"{where}: base")
        if "stations" in raw:
            st = raw["stations"]
            if not isinstance(st, list):
                raise InputError("stations must be a list", where=where)
            out = []
            for i, s in enumerate(st):
                w = f"{where}: stations[{i}]"
                if not isinstance(s, dict):
                    raise InputError("must be an object", where=w)
                bad = set(s) - {"name", "cell", "mean", "sd"}
                if bad or "cell" not in s or "mean" not in s:
                    raise InputError("needs 'cell' [row, col] and 'mean' (optional 'name', 'sd')", where=w)
                r, c = _rc(s["cell"], w)
                out.append(Station(str(s.get("name", "ABCDE"[i % 5])), r, c, _num(s["mean"], w),
                                   _num(s.get("sd", 1.5), w)))
            kw["stations"] = tuple(out)
        for k in ("pace", "reward_min", "reward_max", "epsilon"):
            if k in raw:
                kw[k] = _num(raw[k], f"{where}: {k}")
        if "trials" in raw:
            kw["trials"] = raw["trials"] if isinstance(raw["trials"], int) else _num(raw["trials"], where)
        if "seed" in raw:
            if raw["seed"] is not None and not isinstance(raw["seed"], int):
                raise InputError("seed must be an integer", where=where)
            kw["seed"] = raw["seed"]
    except InputError:
        raise
    except (TypeError, ValueError) as e:
        raise InputError(str(e), where=where) from None
    return StudyConfig(**kw)


def load_config(path: str | Path) -> StudyConfig:
    """Read a study config from ``.json`` or ``.toml``."""
    p = Path(path)
    where = str(p)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror}", where=where) from None
    try:
        raw = tomllib.loads(text) if p.suffix.lower() == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"not valid {'TOML' if p.suffix.lower() == '.toml' else 'JSON'}: {e}", where=where) from None
    return config_from_dict(raw, where)


def _num(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise InputError(f"expected a number, got {v!r}", where=where)
    return float(v)


def _rc(v: Any, where: str) -> tuple[int, int]:
    if not (isinstance(v, list | tuple) and len(v) == 2 and all(isinstance(x, int) for x in v)):
        raise InputError(f"expected [row, col] integers, got {v!r}", where=where)
    return int(v[0]), int(v[1])
