"""Min-interference scheduling, after Zhang & Parker (ICRA 2013): serve whoever, if delayed, blocks most work.

Zhang & Parker order coalition tasks so that the coalitions whose delay would interfere with the most
pending work go first. At a drop point this becomes, precisely:

    key(w) = (−backlog[w.robot], −Σ backlog[r] for r in w's group, arrival, robot id), smallest first,

i.e. first the robot with the most allocated-but-untransferred tasks (its own queue stalls while it waits
here), then the robot whose group has the largest total backlog (the group's pickup point stalls), then
FCFS, then the lower robot id. ``backlog`` is the live per-robot count in ``SchedulerContext`` (it includes
the task the waiting robot holds); a context without it counts as all zeros (plain FCFS).
"""

from __future__ import annotations

from collections.abc import Sequence

from mrsched.scheduling.base import Scheduler, WaitingRobot, fcfs_key


def min_interference_key(w: WaitingRobot, backlog: Sequence[int], group_backlog: Sequence[int]) -> tuple:
    """Sort key of one waiting robot: larger own backlog, then larger group backlog, then FCFS and id."""
    own = backlog[w.robot] if w.robot < len(backlog) else 0
    grp = group_backlog[w.group] if w.group < len(group_backlog) else 0
    return (-own, -grp, *fcfs_key(w))


class MinInterferenceScheduler(Scheduler):
    """Serves the robot whose delay would block the most pending work (Zhang & Parker 2013; docs/design.md §5)."""

    name = "mi"

    def group_backlog(self) -> list[int]:
        """Total backlog of each group, summed over its robots from the live context."""
        out = [0] * self.ctx.n_groups
        for robot, n in enumerate(self.ctx.backlog):
            out[self.ctx.robot_group[robot]] += int(n)
        return out

    def choose(self, drop: int, waiting: Sequence[WaitingRobot], t: float) -> WaitingRobot:
        """The waiting robot with the largest (own backlog, group backlog), ties FCFS then lower id."""
        backlog, grp = self.ctx.backlog, self.group_backlog()
        return min(waiting, key=lambda w: min_interference_key(w, backlog, grp))
