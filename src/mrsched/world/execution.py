"""A scenario's imperfect world: the ``[execution]`` table (delays, random times, planning latency) and the
``[faults]`` table (random breakdowns and scheduled fault events), parsed and checked (docs/design.md §2).

Both are off by default, so a scenario without them runs exactly as before. Every value is checked with one
line naming the file, the field and the value. Targets use the paper's names: robots ``"M3"``, drop points
``"D2"``, cells ``[[x, y], ...]``.

```toml
[execution]
delay_prob = 0.1                  # per robot and step, a move fails and the robot stays
transfer_time = "uniform(50, 60)" # fixed | fixed(s) | uniform(lo, hi) | lognormal(mean, sd), whole seconds
load_time = "fixed"               # "fixed" = the scenario's task.load_time_s
planning_latency_s_per_kexp = 0.5 # re-planned robots hold expansions/1000 × this many seconds
replan_delay_s = 10               # coordinated plans: re-plan once a robot is this far behind (0: never)
model = "grid"                    # how robots drive: "grid" (a cell a second) | "kinematic" (docs/kinematics.md)

[kinematics]                      # the kinematic model's robot (docs/kinematics.md); read only by model = "kinematic"
radius_m = 0.11                   # footprint radius, m
v_max = 0.22                      # top speed, m/s
a_max = 0.5                       # acceleration and braking, m/s²; inf (or 0) = off: top speed at once
turn_rate = 2.84                  # in-place turn rate, rad/s; inf (or 0) = off: turning costs no time
cell_m = 0.25                     # cell side, m (>= 2 radii)

[faults]
robot_mtbf_s = 3600               # exponential time between breakdowns, per mobile robot
robot_mttr_s = 300                # exponential time to repair
drop_mtbf_s = 7200                # the same for each fixed-base robot
drop_mttr_s = 600
carried_load = "wait"             # a broken robot's load waits for the repair ("wait") or is handed over

[[faults.events]]
t_s = 600
kind = "robot"                    # robot | drop | cells | slow
target = "M3"
duration_s = 300
```
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mrsched.errors import InputError
from mrsched.fields import unknown_field

KINEMATICS_FIELDS = ("radius_m", "v_max", "a_max", "turn_rate", "cell_m")
_MAY_BE_OFF = ("a_max", "turn_rate")  # inf: the factor is off
EXECUTION_FIELDS = ("delay_prob", "transfer_time", "load_time", "planning_latency_s_per_kexp", "replan_delay_s",
                    "model")
FAULT_FIELDS = ("robot_mtbf_s", "robot_mttr_s", "drop_mtbf_s", "drop_mttr_s", "carried_load", "events")
EVENT_FIELDS = ("t_s", "kind", "target", "duration_s", "every")
FAULT_KINDS = ("robot", "drop", "cells", "slow")
CARRIED_LOAD = ("wait", "handover")
_DIST = re.compile(r"^\s*(fixed|uniform|lognormal)\s*(?:\(\s*([^)]*)\))?\s*$")


@dataclass(frozen=True)
class Duration:
    """A time distribution: ``fixed`` (the nominal value, or its own), ``uniform(lo, hi)``, ``lognormal(mean, sd)``.

    Draws are whole seconds (the simulator's step), never below ``low``.
    """

    kind: str = "fixed"
    a: float | None = None
    b: float | None = None

    @property
    def is_fixed(self) -> bool:
        return self.kind == "fixed"

    def draw(self, nominal: int, rng: np.random.Generator, low: int = 0) -> int:
        """One duration in whole seconds (``nominal`` for ``fixed`` without a value; no draw is made then)."""
        if self.kind == "fixed":
            return int(nominal if self.a is None else self.a)
        if self.kind == "uniform":
            x = rng.uniform(self.a, self.b)
        else:
            sigma2 = math.log(1.0 + (self.b / self.a) ** 2)
            x = rng.lognormal(math.log(self.a) - sigma2 / 2, math.sqrt(sigma2))
        return max(low, int(round(x)))

    def text(self) -> str:
        if self.kind == "fixed":
            return "fixed" if self.a is None else f"fixed({_num(self.a)})"
        return f"{self.kind}({_num(self.a)}, {_num(self.b)})"


def _num(x: float | None) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class KinematicParams:
    """A differential-drive base on a grid of square cells (SI units: metres, seconds, radians): the
    ``[kinematics]`` table. ``a_max`` and ``turn_rate`` may be ``math.inf``: that factor is off (a robot is at
    top speed at once and stops at once; a turn costs no time)."""

    radius_m: float = 0.11  # footprint radius (TurtleBot3 Burger: 138 x 178 mm, circumscribed ~0.11 m)
    v_max: float = 0.22  # top linear speed, m/s (TurtleBot3 Burger)
    a_max: float = 0.5  # linear acceleration and braking, m/s^2 (a conservative value below its 2.5 m/s^2 limit)
    turn_rate: float = 2.84  # in-place turn rate, rad/s (TurtleBot3 Burger's top angular speed)
    cell_m: float = 0.25  # cell side, m (at least two radii, so robots in distinct cells never overlap)

    def check(self, where: str = "kinematics") -> None:
        """InputError naming the first parameter no robot could have."""
        for name in KINEMATICS_FIELDS:
            v = getattr(self, name)
            off = name in _MAY_BE_OFF and v == math.inf
            if isinstance(v, bool) or not isinstance(v, int | float) or not (off or math.isfinite(v)) or v <= 0:
                raise InputError(f"must be a positive number{' or inf' if name in _MAY_BE_OFF else ''}, got {v!r}",
                                 where=f"{where}.{name}")
        if self.cell_m < 2 * self.radius_m:
            raise InputError(f"must be at least two radii ({2 * self.radius_m:g} m), got {self.cell_m!r}",
                             where=f"{where}.cell_m")

    def drive_time(self, d: float) -> float:
        """Seconds to drive ``d`` metres from rest to rest: d/v + v/a (trapezoid), or 2·sqrt(d/a) (triangle);
        d/v without the acceleration factor (``a_max = inf``)."""
        v, a = self.v_max, self.a_max
        if d <= 0:
            return 0.0
        if d >= v * v / a:
            return d / v + v / a
        return 2.0 * math.sqrt(d / a)

    def turn_time(self, dtheta: float) -> float:
        """Seconds to turn in place by ``dtheta`` radians (its magnitude); 0 with ``turn_rate = inf``."""
        return abs(dtheta) / self.turn_rate


@dataclass(frozen=True)
class ExecutionModel:
    """How moves and transfers go wrong or vary; the defaults are today's perfect world."""

    delay_prob: float = 0.0
    transfer_time: Duration = field(default_factory=Duration)
    load_time: Duration = field(default_factory=Duration)
    planning_latency_s_per_kexp: float = 0.0
    replan_delay_s: int = 0
    model: str = "grid"  # the executor robots follow their plans with (sim/executor.py)
    kinematics: KinematicParams = field(default_factory=KinematicParams)  # the [kinematics] table

    @property
    def perfect(self) -> bool:
        """No delays, random times, latency or re-plans (the robot's kinematic parameters are not imperfections)."""
        return self.without_kinematics() == ExecutionModel()

    def without_kinematics(self) -> ExecutionModel:
        return replace(self, kinematics=KinematicParams())


@dataclass(frozen=True)
class FaultEvent:
    """A scheduled fault: at ``t_s`` the ``target`` (robot index, drop index or cell indices) fails for
    ``duration_s``; ``every`` is a slow robot's pace (one cell every ``every`` steps)."""

    t_s: int
    kind: str
    target: int | tuple[int, ...]
    duration_s: int
    every: int = 2


@dataclass(frozen=True)
class FaultSpec:
    """Random breakdown processes (exponential; None = off) and scheduled events."""

    robot_mtbf_s: float | None = None
    robot_mttr_s: float | None = None
    drop_mtbf_s: float | None = None
    drop_mttr_s: float | None = None
    carried_load: str = "wait"
    events: tuple[FaultEvent, ...] = ()

    @property
    def none(self) -> bool:
        return self.robot_mtbf_s is None and self.drop_mtbf_s is None and not self.events


# --- parsing --------------------------------------------------------------------------------------------------
def _table(raw: Any, known: tuple[str, ...], where: str) -> None:
    """Refuse a value that is not a table, or a table with a key outside ``known`` (one line each)."""
    if not isinstance(raw, dict):
        raise InputError(f"expected a table, got {raw!r}", where=where)
    _unknown(raw, known, where)


def _unknown(table: Mapping[str, Any], known: tuple[str, ...], where: str) -> None:
    for key in table:
        if key not in known:  # with the nearest known field (mrsched.fields), as every other table
            raise unknown_field(str(key), known, f"{where}.{key}")


def _number(raw: Any, where: str, *, lo: float = 0.0, hi: float = math.inf, lo_open: bool = False) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
        raise InputError(f"must be a number, got {raw!r}", where=where)
    if raw < lo or (lo_open and raw == lo) or raw > hi:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]" if hi < math.inf else f"{'>' if lo_open else '>='} {lo:g}"
        raise InputError(f"must be {'in ' if hi < math.inf else ''}{rng}, got {raw!r}", where=where)
    return float(raw)


def _whole(raw: Any, where: str, *, lo: int = 0) -> int:
    if isinstance(raw, bool) or not isinstance(raw, int | float) or int(raw) != raw or raw < lo:
        raise InputError(f"must be a whole number of seconds >= {lo}, got {raw!r}", where=where)
    return int(raw)


def parse_duration(raw: Any, where: str) -> Duration:
    """``"fixed"``, ``"fixed(55)"``, ``"uniform(50, 60)"`` or ``"lognormal(55, 5)"`` → Duration."""
    m = _DIST.match(raw) if isinstance(raw, str) else None
    if m is None:
        raise InputError(f"unknown distribution {raw!r}; use fixed, fixed(s), uniform(lo, hi) or lognormal(mean, sd)",
                         where=where)
    kind, args = m.group(1), m.group(2)
    try:
        vals = [float(v) for v in args.split(",")] if args and args.strip() else []
    except ValueError:
        raise InputError(f"bad numbers in {raw!r}", where=where) from None
    want = {"fixed": (0, 1), "uniform": (2,), "lognormal": (2,)}[kind]
    if len(vals) not in want or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{kind} takes {' or '.join(map(str, want))} number(s), got {raw!r}", where=where)
    if kind == "fixed" and vals and vals[0] < 0:
        raise InputError(f"a duration must be >= 0, got {raw!r}", where=where)
    if kind == "uniform" and not 0 <= vals[0] <= vals[1]:
        raise InputError(f"uniform(lo, hi) needs 0 <= lo <= hi, got {raw!r}", where=where)
    if kind == "lognormal" and not (vals[0] > 0 and vals[1] >= 0):
        raise InputError(f"lognormal(mean, sd) needs mean > 0 and sd >= 0, got {raw!r}", where=where)
    return Duration(kind, *(vals + [None, None])[:2])


def kinematics_from_dict(raw: Any, source: str) -> KinematicParams:
    """The ``[kinematics]`` table (absent: the defaults). ``a_max`` and ``turn_rate`` take ``inf`` or ``0`` for
    "factor off" (0 is the spelling JSON can carry, e.g. a ``--set`` recorded in run.json)."""
    if raw is None:
        return KinematicParams()
    where = f"{source}: kinematics"
    _table(raw, KINEMATICS_FIELDS, where)
    d = KinematicParams()
    vals: dict[str, float] = {}
    for name in KINEMATICS_FIELDS:
        v = raw.get(name, getattr(d, name))
        off = name in _MAY_BE_OFF
        if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v) or v < 0 \
                or (not off and (v == 0 or not math.isfinite(v))):
            raise InputError(f"must be a positive number{' (inf or 0: off)' if off else ''}, got {v!r}",
                             where=f"{where}.{name}")
        vals[name] = math.inf if off and v == 0 else float(v)
    kp = KinematicParams(**vals)
    kp.check(where)
    return kp


def kinematics_to_dict(kp: KinematicParams) -> dict[str, Any]:
    """The ``[kinematics]`` table of ``kp`` (only fields off the defaults; a factor that is off as 0)."""
    d = KinematicParams()
    return {name: (0.0 if getattr(kp, name) == math.inf else getattr(kp, name)) for name in KINEMATICS_FIELDS
            if getattr(kp, name) != getattr(d, name)}


def off_as_zero(overrides: dict[str, Any]) -> dict[str, Any]:
    """Scenario overrides with a kinematic factor set to ``inf`` (off) written as ``0``, the documented other
    spelling of off: run.json, grid.json and the stored runs are JSON, which has no infinity."""
    keys = {f"kinematics.{name}" for name in _MAY_BE_OFF}
    return {k: (0.0 if k in keys and v == math.inf else v) for k, v in overrides.items()}


def execution_from_dict(raw: Any, source: str, kinematics: Any = None) -> ExecutionModel:
    """The ``[execution]`` table (absent: the perfect world), with the ``[kinematics]`` table ``kinematics``."""
    kp = kinematics_from_dict(kinematics, source)
    if raw is None:
        return ExecutionModel(kinematics=kp)
    where = f"{source}: execution"
    _table(raw, EXECUTION_FIELDS, where)
    return ExecutionModel(
        delay_prob=_number(raw.get("delay_prob", 0.0), f"{where}.delay_prob", hi=1.0),
        transfer_time=parse_duration(raw.get("transfer_time", "fixed"), f"{where}.transfer_time"),
        load_time=parse_duration(raw.get("load_time", "fixed"), f"{where}.load_time"),
        planning_latency_s_per_kexp=_number(raw.get("planning_latency_s_per_kexp", 0.0),
                                            f"{where}.planning_latency_s_per_kexp"),
        replan_delay_s=_whole(raw.get("replan_delay_s", 0), f"{where}.replan_delay_s"),
        model=_model(raw.get("model", "grid"), f"{where}.model"),
        kinematics=kp,
    )


def _name_index(raw: Any, prefix: str, n: int, what: str, where: str) -> int:
    if isinstance(raw, str) and re.fullmatch(rf"{prefix}\d+", raw.strip()):
        i = int(raw.strip()[1:]) - 1
        if 0 <= i < n:
            return i
    raise InputError(f"unknown {what} {raw!r}; this scenario has {prefix}1..{prefix}{n}", where=where)


def faults_from_dict(raw: Any, source: str, *, n_robots: int, n_drops: int, width: int, height: int,
                     free: Any) -> FaultSpec:
    """The ``[faults]`` table (absent: no faults), checked against the scenario's robots, drop points and map."""
    if raw is None:
        return FaultSpec()
    where = f"{source}: faults"
    _table(raw, FAULT_FIELDS, where)
    rates = {}
    for key in ("robot_mtbf_s", "robot_mttr_s", "drop_mtbf_s", "drop_mttr_s"):
        rates[key] = None if key not in raw else _number(raw[key], f"{where}.{key}", lo_open=True)
    for kind in ("robot", "drop"):  # a repair time alone is allowed (it waits for a rate, e.g. in a sweep)
        if rates[f"{kind}_mtbf_s"] is not None and rates[f"{kind}_mttr_s"] is None:
            raise InputError(f"{kind}_mtbf_s needs {kind}_mttr_s (the mean time to repair)",
                             where=f"{where}.{kind}_mtbf_s")
    carried = raw.get("carried_load", "wait")
    if carried not in CARRIED_LOAD:
        raise InputError(f"must be one of {', '.join(CARRIED_LOAD)}, got {carried!r}", where=f"{where}.carried_load")
    events_raw = raw.get("events", [])
    if not isinstance(events_raw, list):
        raise InputError(f"expected an array of tables [[faults.events]], got {events_raw!r}",
                         where=f"{where}.events")
    events = []
    for i, ev in enumerate(events_raw):
        w = f"{where}.events[{i}]"
        if not isinstance(ev, dict):
            raise InputError(f"expected a table, got {ev!r}", where=w)
        _unknown(ev, EVENT_FIELDS, w)
        for key in ("t_s", "kind", "target", "duration_s"):
            if key not in ev:
                raise InputError(f"missing field {key!r}", where=w)
        kind = ev["kind"]
        if kind not in FAULT_KINDS:
            raise InputError(f"unknown fault kind {kind!r}; use {', '.join(FAULT_KINDS)}", where=f"{w}.kind")
        target: int | tuple[int, ...]
        if kind in ("robot", "slow"):
            target = _name_index(ev["target"], "M", n_robots, "robot", f"{w}.target")
        elif kind == "drop":
            target = _name_index(ev["target"], "D", n_drops, "drop point", f"{w}.target")
        else:
            target = _cells(ev["target"], f"{w}.target", width, height, free)
        every = _whole(ev.get("every", 2), f"{w}.every", lo=2) if kind == "slow" else 2
        if "every" in ev and kind != "slow":
            raise InputError("only a 'slow' event takes 'every'", where=f"{w}.every")
        events.append(FaultEvent(t_s=_whole(ev["t_s"], f"{w}.t_s"), kind=kind, target=target,
                                 duration_s=_whole(ev["duration_s"], f"{w}.duration_s", lo=1), every=every))
    events.sort(key=lambda e: e.t_s)  # stable: same-time events keep the file's order
    return FaultSpec(carried_load=carried, events=tuple(events), **rates)


def _cells(raw: Any, where: str, width: int, height: int, free: Any) -> tuple[int, ...]:
    if not isinstance(raw, list) or not raw:
        raise InputError(f"expected a non-empty list of [x, y] cells, got {raw!r}", where=where)
    out = []
    for c in raw:
        if not (isinstance(c, list) and len(c) == 2 and all(type(v) is int for v in c)):
            raise InputError(f"expected [x, y] integers, got {c!r}", where=where)
        x, y = c
        if not (0 <= x < width and 0 <= y < height):
            raise InputError(f"cell [{x}, {y}] is off the {width}×{height} map", where=where)
        if not free[y * width + x]:
            raise InputError(f"cell [{x}, {y}] is a wall", where=where)
        out.append(y * width + x)
    return tuple(out)


def _model(raw: Any, where: str) -> str:
    if not isinstance(raw, str) or not raw.strip():
        raise InputError(f"expected an executor name such as \"grid\" or \"kinematic\", got {raw!r}", where=where)
    return raw.strip()


def execution_to_dict(ex: ExecutionModel) -> dict[str, Any]:
    """The ``[execution]`` table of ``ex`` (only fields that differ from the perfect world; the kinematic
    parameters are the ``[kinematics]`` table, :func:`kinematics_to_dict`)."""
    d = ExecutionModel()
    out: dict[str, Any] = {}
    if ex.delay_prob != d.delay_prob:
        out["delay_prob"] = ex.delay_prob
    if ex.transfer_time != d.transfer_time:
        out["transfer_time"] = ex.transfer_time.text()
    if ex.load_time != d.load_time:
        out["load_time"] = ex.load_time.text()
    if ex.planning_latency_s_per_kexp:
        out["planning_latency_s_per_kexp"] = ex.planning_latency_s_per_kexp
    if ex.replan_delay_s:
        out["replan_delay_s"] = ex.replan_delay_s
    if ex.model != d.model:
        out["model"] = ex.model
    return out


def faults_to_dict(fs: FaultSpec, width: int) -> dict[str, Any]:
    """The ``[faults]`` table of ``fs`` (empty when there are none)."""
    out: dict[str, Any] = {}
    for key in ("robot_mtbf_s", "robot_mttr_s", "drop_mtbf_s", "drop_mttr_s"):
        if getattr(fs, key) is not None:
            out[key] = getattr(fs, key)
    if fs.carried_load != "wait":
        out["carried_load"] = fs.carried_load
    events = []
    for e in fs.events:
        if e.kind == "cells":
            target: Any = [[c % width, c // width] for c in e.target]  # type: ignore[union-attr]
        else:
            target = f"{'D' if e.kind == 'drop' else 'M'}{int(e.target) + 1}"  # type: ignore[arg-type]
        ev = {"t_s": e.t_s, "kind": e.kind, "target": target, "duration_s": e.duration_s}
        if e.kind == "slow":
            ev["every"] = e.every
        events.append(ev)
    if events:
        out["events"] = events
    return out
