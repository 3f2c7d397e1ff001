"""The fault book of one run: which robots, fixed-base robots and cells are down, until when, and why.

Faults come from three sources: the scenario's random processes (exponential times between failures and to
repair, per mobile robot and per fixed-base robot, drawn from the run's own fault stream), its scheduled
``[[faults.events]]``, and the operator. The book only keeps time; the engine applies what a fault does.
Every fault that happened is logged (faults.json). Draws happen at fixed simulated times in robot/drop order,
so a seed fixes every fault.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mrsched.world.execution import FaultSpec

OPEN = math.inf  # an operator's fault lasts until the operator ends it


@dataclass
class Fault:
    """One fault: ``kind`` robot | drop | cell | slow on ``target`` (robot, drop or cell index) over
    [start_s, end_s); ``every`` is a slow robot's pace; ``event`` groups cells blocked together."""

    kind: str
    target: int
    start_s: int
    end_s: float
    source: str  # random | scheduled | operator
    every: int = 1
    event: int = -1
    who: str = ""


class FaultBook:
    """Active faults keyed by (kind, target), the random processes' next failures, and the log of events."""

    def __init__(self, spec: FaultSpec, n_robots: int, n_drops: int, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng
        self.active: dict[tuple[str, int], Fault] = {}
        self.log: list[dict[str, Any]] = []
        self._pending = list(spec.events)  # sorted by t_s
        self._next_fail: dict[tuple[str, int], float] = {}
        if spec.robot_mtbf_s is not None:
            for r in range(n_robots):
                self._next_fail[("robot", r)] = self._draw(spec.robot_mtbf_s, 0)
        if spec.drop_mtbf_s is not None:
            for j in range(n_drops):
                self._next_fail[("drop", j)] = self._draw(spec.drop_mtbf_s, 0)

    def _draw(self, mean: float, after: float) -> float:
        return after + max(1, math.ceil(self.rng.exponential(mean)))

    def _repair_s(self, kind: str) -> int:
        mean = self.spec.robot_mttr_s if kind == "robot" else self.spec.drop_mttr_s
        return max(1, math.ceil(self.rng.exponential(mean)))

    def is_down(self, kind: str, target: int) -> bool:
        return (kind, target) in self.active

    def begin(self, kind: str, target: int, t: int, end: float, source: str, *, every: int = 1,
              event: int = -1, who: str = "") -> Fault | None:
        """Start a fault (None if the target is already down: the longer end wins)."""
        key = (kind, target)
        if key in self.active:
            f = self.active[key]
            f.end_s = max(f.end_s, end)
            if kind == "slow":
                f.every = max(f.every, every)
            return None
        f = Fault(kind, target, t, end, source, every, event, who)
        self.active[key] = f
        return f

    def end(self, kind: str, target: int, t: int) -> Fault | None:
        """End the fault on ``target`` now (None if it was not down)."""
        f = self.active.pop((kind, target), None)
        if f is None:
            return None
        f.end_s = t
        if (kind in ("robot", "drop") and f.source == "random") and (kind, target) in self._next_fail:
            self._next_fail[(kind, target)] = self._draw(
                self.spec.robot_mtbf_s if kind == "robot" else self.spec.drop_mtbf_s, t)  # type: ignore[arg-type]
        return f

    def due(self, t: int) -> tuple[list[Fault], list[Fault]]:
        """The faults that end and those that start at ``t`` (ends first), in a fixed order."""
        ends = sorted((f for f in self.active.values() if f.end_s <= t), key=lambda f: (f.kind, f.target))
        for f in ends:
            self.end(f.kind, f.target, t)
        starts: list[Fault] = []
        while self._pending and self._pending[0].t_s <= t:
            ev = self._pending.pop(0)
            n_ev = len(self.log) + len(starts)
            targets = ev.target if isinstance(ev.target, tuple) else (ev.target,)
            kind = "cell" if ev.kind == "cells" else ev.kind
            for target in targets:
                f = self.begin(kind, target, t, t + ev.duration_s, "scheduled", every=ev.every, event=n_ev)
                if f is not None:
                    starts.append(f)
        for key in sorted(self._next_fail):
            if self._next_fail[key] <= t:
                if key in self.active:  # already down (an event or the operator): try again after it
                    self._next_fail[key] = self._draw(
                        self.spec.robot_mtbf_s if key[0] == "robot" else self.spec.drop_mtbf_s,  # type: ignore[arg-type]
                        t)
                    continue
                self._next_fail[key] = math.inf  # redrawn at the repair
                f = self.begin(key[0], key[1], t, t + self._repair_s(key[0]), "random")
                if f is not None:
                    starts.append(f)
        return ends, starts

    def downtime_s(self, t: int) -> float:
        """Robot and fixed-base robot seconds down so far (ongoing faults count up to ``t``)."""
        done = sum(e["end_s"] - e["t_s"] for e in self.log if e["kind"] in ("robot", "drop") and e["end_s"] is not None)
        ongoing = sum(t - f.start_s for f in self.active.values() if f.kind in ("robot", "drop"))
        return float(done + ongoing)

    def record(self, f: Fault, name: str, **extra: Any) -> dict[str, Any]:
        """Log a fault that started (its end is filled in when it ends)."""
        entry = {"t_s": f.start_s, "end_s": None, "kind": f.kind, "target": name, "source": f.source, **extra}
        if f.who:
            entry["who"] = f.who
        if f.kind == "slow":
            entry["every"] = f.every
        self.log.append(entry)
        f.event = len(self.log) - 1
        return entry

    def closed(self, f: Fault) -> None:
        """A fault ended: write its end into its log entry."""
        if 0 <= f.event < len(self.log):
            self.log[f.event]["end_s"] = int(f.end_s)
