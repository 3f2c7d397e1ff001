"""Rate-monotonic scheduling: fixed priority by shortest period (Liu & Layland; the paper's baseline [27]).

The period of a mobile robot is its nominal cycle time home → pickup → drop → home from grid distances
(``SchedulerContext.cycle_time_s``), so robots that come back most often are served first. The priority is
fixed for the run, non-preemptive (a transfer in progress is never interrupted: the simulator only asks a free
fixed-base robot) and blind to demand. Ties: FCFS, then lower robot id.
"""

from __future__ import annotations

from collections.abc import Sequence

from mrsched.scheduling.base import Scheduler, WaitingRobot, fcfs_key


class RateMonotonicScheduler(Scheduler):
    """Serves the waiting robot with the shortest nominal cycle time (its period); ties FCFS then id."""

    name = "rm"

    def choose(self, drop: int, waiting: Sequence[WaitingRobot], t: float) -> WaitingRobot:
        """The waiting robot with the shortest period; equal periods go FCFS, then to the lower id."""
        period = self.ctx.cycle_time_s
        return min(waiting, key=lambda w: (float(period[w.robot]), *fcfs_key(w)))
