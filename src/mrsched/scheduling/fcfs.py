"""First-come-first-served: serve the robot that has waited longest (the paper's FCFS baseline [27])."""

from __future__ import annotations

from collections.abc import Sequence

from mrsched.scheduling.base import Scheduler, WaitingRobot, fcfs_key


class FCFSScheduler(Scheduler):
    """Serves the earliest arrival in the waiting bay, ties by lower robot id (docs/design.md §5)."""

    name = "fcfs"

    def choose(self, drop: int, waiting: Sequence[WaitingRobot], t: float) -> WaitingRobot:
        """The waiting robot with the earliest bay arrival (then lower id)."""
        return min(waiting, key=fcfs_key)
