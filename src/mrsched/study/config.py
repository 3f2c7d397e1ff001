"""The user study's configuration: scene, hidden station reward distributions, design controls, texts.

The paper (§III-C) does not publish its stations' distributions or its scene, so the defaults below are
ours (docs/study.md): a 19 × 13 grid (x = column, y = row) with one wall, the base at the bottom centre, five
stations at different path distances from it, and Normal rewards whose best mean sits at a far station, so
that minimising travel and maximising reward pull in different directions — the trade-off the paper observed.
Cells are ``[x, y]`` everywhere (files, wire, docs). A JSON or TOML file (``--study-config FILE``) overrides
any field.
"""

from __future__ import annotations

import difflib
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
    """A station: its name, its cell ``(x, y)`` and the Normal reward distribution it starts with."""

    name: str
    x: int
    y: int
    mean: float
    sd: float


@dataclass(frozen=True)
class Reward:
    """A reward distribution Normal(mean, sd), clipped to the reward range and rounded to 1 decimal."""

    mean: float
    sd: float


DEFAULT_STATIONS = (
    Station("A", 6, 10, 3.0, 1.5),
    Station("B", 2, 7, 4.5, 1.5),
    Station("C", 9, 1, 8.0, 1.5),
    Station("D", 16, 3, 6.5, 1.5),
    Station("E", 14, 9, 5.0, 1.5),
)

QUESTIONNAIRES = ("tlx", "trust", "sus")

DEFAULT_CONSENT = (
    "You are invited to take part in a study of how people choose among robot tasks. You will press buttons "
    "that send a robot to one of five stations; each station gives a reward, and you try to collect as much "
    "reward as you can. We record your button presses, their times, "
    "your answers to short questionnaires and the demographic answers you give. The data carry no name and "
    "are used for research only. Taking part is voluntary: you may stop at any time without giving a reason. "
    "By pressing \"I agree\" you confirm that you are 18 or older, have read this text and agree to take part."
)

DEFAULT_INSTRUCTIONS = {
    "practice": "Practice. Press a station's button to send your green robot there; it drives to the base "
                "first and on to the station. On arrival the station's reward appears above it in green. "
                "These trials only let you get used to the controls: they are not scored.",
    "1": "Your robot (green) is alone. Each press sends it via the base to the station you chose; the reward "
         "appears above the station when the robot arrives. Collect as much reward as you can. The stations' "
         "rewards are new: what you learned before does not carry over.",
    "2": "Your robot (green) now works beside an autonomous agent (yellow). On each press the agent picks a "
         "station on its own and drives there too; its reward appears in yellow. A trial ends when both "
         "robots have arrived. Collect as much reward as you can; the agent's rewards show you what it found. "
         "The stations' rewards are new.",
    "3": "There are no robots this time: each press shows the chosen station's reward at once. Collect as much "
         "reward as you can. The stations' rewards are new.",
}


@dataclass(frozen=True)
class StudyConfig:
    """Everything the study server needs to run sessions; hidden parts never reach participants."""

    map: tuple[str, ...] = tuple(DEFAULT_MAP)
    base: tuple[int, int] = (9, 12)  # (x, y)
    stations: tuple[Station, ...] = DEFAULT_STATIONS
    trials: int = 15
    practice_trials: int = 3  # 0 = no practice session
    pace: float = 2.0  # cells per second
    reward_min: float = 0.0
    reward_max: float = 10.0
    epsilon: float = 0.1  # the DARTS agent's exploration rate
    seed: int | None = None  # root seed of the reward draws; None = a fresh random seed per session
    permute_stations: bool = True  # a seeded permutation of the reward distributions over stations per session
    case_rewards: tuple[tuple[int, tuple[Reward, ...]], ...] = ()  # per case (0 = practice): its own distributions
    consent_text: str = DEFAULT_CONSENT
    instructions: tuple[tuple[str, str], ...] = tuple(DEFAULT_INSTRUCTIONS.items())
    questionnaires: tuple[str, ...] = QUESTIONNAIRES
    cases: tuple[int, ...] = field(default=(1, 2, 3), init=False)

    def __post_init__(self) -> None:
        where = "study config"
        if not self.map or any(len(r) != len(self.map[0]) for r in self.map):
            raise InputError("map rows must be non-empty and of equal length", where=where)
        grid = self.grid()
        if len(self.stations) != 5:
            raise InputError(f"the study needs exactly 5 stations, got {len(self.stations)}", where=where)
        cells = [self.base] + [(s.x, s.y) for s in self.stations]
        for xy in cells:
            if not grid.in_bounds(xy[1], xy[0]) or not grid.is_free(grid.cell(xy[1], xy[0])):
                raise InputError(f"cell {list(xy)} ([x, y]) is outside the map or blocked", where=where)
        if len(set(cells)) != len(cells):
            raise InputError("base and stations must be on distinct cells", where=where)
        b = self.base_cell()
        for s, c in zip(self.stations, self.station_cells(), strict=True):
            if not grid.reachable(b, c):
                raise InputError(f"station {s.name} is unreachable from the base", where=where)
            if not (s.sd >= 0):
                raise InputError(f"station {s.name}: sd must be >= 0", where=where)
        if not (self.reward_max > self.reward_min):
            raise InputError("reward_max must exceed reward_min", where=where)
        if int(self.trials) != self.trials or not 1 <= self.trials <= 1000:
            raise InputError(f"trials must be an integer in [1, 1000], got {self.trials!r}", where=where)
        if int(self.practice_trials) != self.practice_trials or not 0 <= self.practice_trials <= 100:
            raise InputError(f"practice_trials must be an integer in [0, 100], got {self.practice_trials!r}",
                             where=where)
        if not (0 < self.pace <= 1000):
            raise InputError(f"pace must be in (0, 1000] cells/s, got {self.pace!r}", where=where)
        if not 0 <= self.epsilon <= 1:
            raise InputError(f"epsilon must be in [0, 1], got {self.epsilon!r}", where=where)
        for case, rewards in self.case_rewards:
            if case not in (0, 1, 2, 3) or len(rewards) != 5 or any(not (r.sd >= 0) for r in rewards):
                raise InputError(f"case_rewards[{case}] needs 5 {{mean, sd >= 0}} for a case 0 (practice)..3",
                                 where=where)
        bad = [q for q in self.questionnaires if q not in QUESTIONNAIRES]
        if bad:
            raise InputError(f"unknown questionnaire {bad[0]!r}; known: {', '.join(QUESTIONNAIRES)}", where=where)

    def grid(self) -> Grid:
        return Grid.from_lines(list(self.map))

    def base_cell(self) -> int:
        return self.base[1] * len(self.map[0]) + self.base[0]

    def station_cells(self) -> list[int]:
        w = len(self.map[0])
        return [s.y * w + s.x for s in self.stations]

    def rewards_of(self, case: int) -> tuple[Reward, ...]:
        """The distributions a case starts from (before the session's permutation): its own, or the stations'."""
        for c, rewards in self.case_rewards:
            if c == case:
                return rewards
        return tuple(Reward(s.mean, s.sd) for s in self.stations)

    def instruction(self, case: int) -> str:
        key = "practice" if case == 0 else str(case)
        return dict(self.instructions).get(key) or DEFAULT_INSTRUCTIONS[key]

    def scene(self) -> dict[str, Any]:
        """What the participant page draws: geometry only (cells ``[x, y]``), no distributions."""
        return {
            "map": list(self.map),
            "base": list(self.base),
            "stations": [{"index": i, "name": s.name, "cell": [s.x, s.y]} for i, s in enumerate(self.stations)],
            "reward_range": [self.reward_min, self.reward_max],
        }

    def to_dict(self) -> dict[str, Any]:
        """The config as a file would spell it (cells ``[x, y]``)."""
        return {
            "map": list(self.map), "base": list(self.base),
            "stations": [{"name": s.name, "cell": [s.x, s.y], "mean": s.mean, "sd": s.sd} for s in self.stations],
            "trials": self.trials, "practice_trials": self.practice_trials, "pace": self.pace,
            "reward_min": self.reward_min, "reward_max": self.reward_max, "epsilon": self.epsilon,
            "seed": self.seed, "permute_stations": self.permute_stations,
            "case_rewards": {("practice" if c == 0 else str(c)): [asdict(r) for r in rs]
                             for c, rs in self.case_rewards},
            "consent_text": self.consent_text, "instructions": dict(self.instructions),
            "questionnaires": list(self.questionnaires),
        }

    def replace(self, **kw: Any) -> StudyConfig:
        d = {k: v for k, v in self.__dict__.items() if k != "cases"}
        d.update(kw)
        return StudyConfig(**d)


_FIELDS = ("map", "base", "stations", "trials", "practice_trials", "pace", "reward_min", "reward_max", "epsilon",
           "seed", "permute_stations", "case_rewards", "consent_text", "instructions", "questionnaires")


def _unknown(key: str, known: tuple[str, ...] | list[str], where: str) -> InputError:
    hint = difflib.get_close_matches(key, list(known), n=1, cutoff=0.6)
    tail = f" (did you mean {hint[0]}?)" if hint else f" (known: {', '.join(sorted(known))})"
    return InputError(f"unknown field {key!r}{tail}", where=where)


def config_from_dict(raw: dict[str, Any], where: str = "study config") -> StudyConfig:
    """Build a config from parsed JSON/TOML, defaults for absent fields; InputError names the bad field."""
    if not isinstance(raw, dict):
        raise InputError("must be an object/table", where=where)
    for k in raw:
        if k not in _FIELDS:
            raise _unknown(k, _FIELDS, where)
    kw: dict[str, Any] = {}
    try:
        if "map" in raw:
            if not isinstance(raw["map"], list) or not all(isinstance(r, str) for r in raw["map"]):
                raise InputError("map must be a list of strings ('@' = blocked)", where=f"{where}: map")
            kw["map"] = tuple(raw["map"])
        if "base" in raw:
            kw["base"] = _xy(raw["base"], f"{where}: base")
        if "stations" in raw:
            kw["stations"] = _stations(raw["stations"], where)
        for k in ("pace", "reward_min", "reward_max", "epsilon"):
            if k in raw:
                kw[k] = _num(raw[k], f"{where}: {k}")
        for k in ("trials", "practice_trials"):
            if k in raw:
                kw[k] = raw[k] if isinstance(raw[k], int) and not isinstance(raw[k], bool) else _num(
                    raw[k], f"{where}: {k}")
        if "seed" in raw:
            if raw["seed"] is not None and (isinstance(raw["seed"], bool) or not isinstance(raw["seed"], int)):
                raise InputError(f"must be an integer, got {raw['seed']!r}", where=f"{where}: seed")
            kw["seed"] = raw["seed"]
        if "permute_stations" in raw:
            if not isinstance(raw["permute_stations"], bool):
                raise InputError("must be true or false", where=f"{where}: permute_stations")
            kw["permute_stations"] = raw["permute_stations"]
        if "case_rewards" in raw:
            kw["case_rewards"] = _case_rewards(raw["case_rewards"], f"{where}: case_rewards")
        if "consent_text" in raw:
            if not isinstance(raw["consent_text"], str) or not raw["consent_text"].strip():
                raise InputError("must be a non-empty string", where=f"{where}: consent_text")
            kw["consent_text"] = raw["consent_text"]
        if "instructions" in raw:
            ins = raw["instructions"]
            w = f"{where}: instructions"
            if not isinstance(ins, dict) or not all(isinstance(v, str) for v in ins.values()):
                raise InputError("must be a table of texts keyed practice, 1, 2, 3", where=w)
            for k in ins:
                if k not in DEFAULT_INSTRUCTIONS:
                    raise _unknown(k, list(DEFAULT_INSTRUCTIONS), w)
            kw["instructions"] = tuple({**DEFAULT_INSTRUCTIONS, **ins}.items())
        if "questionnaires" in raw:
            q = raw["questionnaires"]
            if not isinstance(q, list) or not all(isinstance(x, str) for x in q):
                raise InputError(f"must be a list drawn from {list(QUESTIONNAIRES)}", where=f"{where}: questionnaires")
            kw["questionnaires"] = tuple(q)
    except InputError:
        raise
    except (TypeError, ValueError) as e:
        raise InputError(str(e), where=where) from None
    return StudyConfig(**kw)


def _stations(st: Any, where: str) -> tuple[Station, ...]:
    if not isinstance(st, list):
        raise InputError("stations must be a list", where=where)
    out = []
    for i, s in enumerate(st):
        w = f"{where}: stations[{i}]"
        if not isinstance(s, dict):
            raise InputError("must be an object", where=w)
        for k in s:
            if k not in ("name", "cell", "mean", "sd"):
                raise _unknown(k, ["name", "cell", "mean", "sd"], w)
        if "cell" not in s or "mean" not in s:
            raise InputError("needs 'cell' [x, y] and 'mean' (optional 'name', 'sd')", where=w)
        x, y = _xy(s["cell"], w)
        out.append(Station(str(s.get("name", "ABCDE"[i % 5])), x, y, _num(s["mean"], w), _num(s.get("sd", 1.5), w)))
    return tuple(out)


def _case_rewards(raw: Any, where: str) -> tuple[tuple[int, tuple[Reward, ...]], ...]:
    if not isinstance(raw, dict):
        raise InputError("must be a table keyed by case (practice, 1, 2, 3)", where=where)
    out = []
    for k, v in raw.items():
        case = {"practice": 0, "0": 0, "1": 1, "2": 2, "3": 3}.get(str(k))
        if case is None:
            raise InputError(f"unknown case {k!r}; use practice, 1, 2 or 3", where=where)
        w = f"{where}.{k}"
        if not isinstance(v, list) or len(v) != 5:
            raise InputError("needs a list of 5 {mean, sd}, one per station", where=w)
        rs = []
        for i, r in enumerate(v):
            if not isinstance(r, dict) or "mean" not in r or set(r) - {"mean", "sd"}:
                raise InputError("needs {mean, sd}", where=f"{w}[{i}]")
            rs.append(Reward(_num(r["mean"], f"{w}[{i}]"), _num(r.get("sd", 1.5), f"{w}[{i}]")))
        out.append((case, tuple(rs)))
    return tuple(sorted(out))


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


def _xy(v: Any, where: str) -> tuple[int, int]:
    if not (isinstance(v, list | tuple) and len(v) == 2 and all(isinstance(x, int) and not isinstance(x, bool)
                                                                 for x in v)):
        raise InputError(f"expected a cell [x, y] of integers, got {v!r}", where=where)
    return int(v[0]), int(v[1])
