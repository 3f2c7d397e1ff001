"""The Scheduler interface: which waiting mobile robot a free fixed-base robot serves next (docs/design.md §5)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from mrsched.types import Task


@dataclass(frozen=True)
class WaitingRobot:
    """A mobile robot in a drop point's waiting bay, holding the load of ``task``."""

    robot: int
    group: int
    arrival_s: float  # arrival in the waiting bay
    task: int


@dataclass
class SchedulerContext:
    """What a scheduler may know of the warehouse; never the generator's probabilities.

    ``backlog`` is updated in place by the simulator: tasks allocated to each robot and not yet transferred.
    """

    n_groups: int
    n_drops: int
    robot_group: list[int]
    cycle_time_s: list[float]  # nominal home → pickup → drop → home, from grid distances, per robot
    backlog: list[int] = field(default_factory=list)
    # robots on their way to a drop point holding a bay cell, ``arrival_s`` = expected arrival (darts:lookahead)
    incoming: Callable[[int], Sequence[WaitingRobot]] | None = None


def fcfs_key(w: WaitingRobot) -> tuple[float, int]:
    """The tie-break every scheduler uses: earliest arrival in the bay, then lower robot id."""
    return (w.arrival_s, w.robot)


class Scheduler(ABC):
    """Chooses, at one drop point, the waiting robot to serve next. One instance serves all drop points."""

    name: ClassVar[str] = "base"

    def reset(self, ctx: SchedulerContext, rng: np.random.Generator) -> None:
        """Start a new run; called once before the first task."""
        self.ctx = ctx
        self.rng = rng

    def on_task_allocated(self, task: Task, group: int, t: float) -> None:  # noqa: B027
        """Feedback from the environment: ``task`` was allocated to a robot of ``group`` at time ``t``."""

    @abstractmethod
    def choose(self, drop: int, waiting: Sequence[WaitingRobot], t: float) -> WaitingRobot:
        """Return one element of ``waiting`` (never empty) to serve next at drop point ``drop``."""

    def on_demand_shift(self, true_p: Sequence[float]) -> None:  # noqa: B027
        """The generator's true demand changed (a non-stationary scenario). Only an oracle may use it."""

    def on_drop_status(self, drop: int, up: bool, t: float) -> None:  # noqa: B027
        """The fixed-base robot of ``drop`` went down (``up`` False) or came back (True) at ``t``."""

    def applied_overrides(self) -> list[dict[str, Any]]:
        """The human overrides applied so far (JSON-able dicts); a plain scheduler applies none."""
        return []

    def snapshot(self) -> dict[str, Any]:
        """What the scheduler believes now (e.g. κ and demand estimates), recorded over time; JSON-able."""
        return {}
