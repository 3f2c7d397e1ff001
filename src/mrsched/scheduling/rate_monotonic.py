"""Rate-monotonic scheduling: fixed priority by shortest period (Liu & Layland; the paper's baseline [27]).

The paper cites rate-monotonic scheduling without saying what a period is. Two readings, by option ``period``:

* ``cycle`` (default): the period of a mobile robot is its nominal cycle time home → pickup → drop → home from
  grid distances (``SchedulerContext.cycle_time_s``), so robots that come back most often are served first. The
  priority is fixed for the run and blind to demand: a property of the layout.
* ``observed``: textbook RM ranks jobs by their release rate. Here a release is a task of group Ψi allocated
  with drop point D_j, and the period of Ψi at D_j is the mean time between its successive releases there,
  estimated online from the allocations the scheduler is told of (a group with fewer than two releases at a
  drop point has no period yet and ranks last). The period of Ψi at D_j estimates 1 / (λ p_i q_ij), so this
  reading orders by the observed rate of each task type at each drop point.

Both are non-preemptive (a transfer in progress is never interrupted: the simulator only asks a free
fixed-base robot). Ties: FCFS, then lower robot id (docs/design.md §5).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mrsched.registry import Options, configure, option
from mrsched.scheduling.base import Scheduler, SchedulerContext, WaitingRobot, fcfs_key
from mrsched.types import Task

#: rm:period values.
PERIODS = ("cycle", "observed")


@dataclass(frozen=True)
class RateMonotonicOptions(Options):
    """Options of ``rm``."""

    period: str = option("cycle", "a robot's period: cycle (nominal home→pickup→drop→home) or observed (the "
                         "gap between its group's releases)", choices=PERIODS)


class RateMonotonicScheduler(Scheduler):
    """Serves the waiting robot with the shortest period (nominal cycle, or observed release gap); ties FCFS, id."""

    name = "rm"

    def __init__(self, options: RateMonotonicOptions | None = None, **changes: Any) -> None:
        self.options = configure(RateMonotonicOptions, options, changes)
        self.period = self.options.period
        self._first: list[list[float]] = []
        self._last: list[list[float]] = []
        self._count: list[list[int]] = []

    def reset(self, ctx: SchedulerContext, rng: np.random.Generator) -> None:
        """Start a run with no releases observed."""
        super().reset(ctx, rng)
        self._first = [[0.0] * ctx.n_groups for _ in range(ctx.n_drops)]
        self._last = [[0.0] * ctx.n_groups for _ in range(ctx.n_drops)]
        self._count = [[0] * ctx.n_groups for _ in range(ctx.n_drops)]

    def on_task_allocated(self, task: Task, group: int, t: float) -> None:
        """Count a release of ``group`` at the task's drop point (used with period=observed)."""
        if self.period != "observed":
            return
        j = task.drop
        if self._count[j][group] == 0:
            self._first[j][group] = float(t)
        self._last[j][group] = float(t)
        self._count[j][group] += 1

    def observed_period(self, drop: int, group: int) -> float:
        """Mean time between successive releases of ``group`` at ``drop`` so far (inf before the second)."""
        n = self._count[drop][group]
        if n < 2:
            return math.inf
        return (self._last[drop][group] - self._first[drop][group]) / (n - 1)

    def choose(self, drop: int, waiting: Sequence[WaitingRobot], t: float) -> WaitingRobot:
        """The waiting robot with the shortest period; equal periods go FCFS, then to the lower id."""
        if self.period == "observed":
            return min(waiting, key=lambda w: (self.observed_period(drop, w.group), *fcfs_key(w)))
        period = self.ctx.cycle_time_s
        return min(waiting, key=lambda w: (float(period[w.robot]), *fcfs_key(w)))

    def snapshot(self) -> dict[str, Any]:
        """With period=observed: the observed period per drop point and group (None before two releases)."""
        if self.period != "observed":
            return {}
        return {"period_by_drop": [
            [None if math.isinf(p) else round(p, 3) for p in (self.observed_period(j, g) for g in range(len(row)))]
            for j, row in enumerate(self._count)
        ]}
