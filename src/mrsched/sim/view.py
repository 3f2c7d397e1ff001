"""The simulator's public read model: a frozen view of a run at one step, and the robot states.

``Simulation.view()`` builds it on demand (never in the step loop), so consoles and tests read a consistent
snapshot instead of the engine's mutable lists. Cells are grid cell indices; ``xy`` of the grid turns them into
``(x, y)`` (x = column, y = row).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, make_dataclass
from enum import IntEnum
from typing import Any


class RobotState(IntEnum):
    """What a mobile robot is doing (docs/design.md §2)."""

    IDLE = 0  # parked, nothing allocated
    RETURNING = 1  # driving home with an empty queue
    TO_PICKUP = 2  # driving to its loading cell at P_i
    LOADING = 3  # being loaded
    HOLDING = 4  # loaded, waiting for a bay cell of its drop point
    TO_DROP = 5  # driving to its granted bay cell
    IN_BAY = 6  # waiting in the bay to be served
    SERVING = 7  # the fixed-base robot is taking its load

    @property
    def label(self) -> str:
        """The name used on the wire and in logs (``"to_pickup"``, ``"holding"``…)."""
        return self.name.lower()


@dataclass(frozen=True)
class RobotView:
    """One mobile robot: cell, state, group Ψ, current task and its drop point (-1: none), queued task ids.

    ``plan`` is the robot's remaining planned cells, from its current cell on (just its cell when it stands
    still), so consoles draw paths without reading the engine's mutable ``path``/``pidx``.
    """

    id: int
    cell: int
    state: RobotState
    group: int
    task: int
    drop: int
    queue: tuple[int, ...]
    goal: int
    broken: bool = False
    slow_every: int = 1  # moves one cell every this many steps (1: normal speed)
    plan: tuple[int, ...] = ()  # remaining planned cells, plan[0] == cell (empty only if built without one)


@dataclass(frozen=True)
class WaitingView:
    """A robot in a drop point's waiting bay."""

    robot: int
    group: int
    task: int
    arrival_s: float


@dataclass(frozen=True)
class TransferView:
    """The fixed-base robot's current transfer at a drop point."""

    robot: int
    task: int
    start_s: float
    end_s: float


@dataclass(frozen=True)
class DropView:
    """One drop point: its transfer (None when idle), bay cells, free bay cells, waiting list, open or down."""

    id: int
    serving: TransferView | None
    bay: tuple[int, ...]
    bay_free: tuple[int, ...]
    waiting: tuple[WaitingView, ...]
    holding: tuple[int, ...]  # loaded robots waiting for a bay cell, in request order
    down: bool = False


@dataclass(frozen=True)
class RunCounters:
    """Counters of one run (what summary.json reports beside the task metrics)."""

    replans: int = 0
    fallbacks: int = 0
    blocked_moves: int = 0
    deadlock_replans: int = 0
    planner_time_s: float = 0.0
    planner_calls: int = 0
    planner_expansions: int = 0
    collisions: int = 0
    moves: int = 0
    delayed_moves: int = 0
    robot_faults: int = 0
    drop_faults: int = 0
    cell_faults: int = 0
    slowdowns: int = 0
    reallocations: int = 0
    downtime_s: float = 0.0
    fault_wait_s: float = 0.0  # robot-seconds a task's robot waited because of a fault
    adg_waits: int = 0  # steps a robot waited for the robots planned before it in a cell (robust execution)
    delay_replans: int = 0


#: The engine's mutable tally with the same fields; ``counters()`` freezes it into a RunCounters.
Tally = make_dataclass("Tally", [(f.name, f.type, f.default) for f in fields(RunCounters)])


def freeze_counters(tally: Any) -> RunCounters:
    """A frozen copy of the engine's tally."""
    return RunCounters(**{f.name: getattr(tally, f.name) for f in fields(RunCounters)})


@dataclass(frozen=True)
class SimView:
    """The whole run at time ``t``: robots, drop points, counters, blocked cells and the scheduler's snapshot."""

    t: int
    released: int
    done: int
    total: int
    robots: tuple[RobotView, ...]
    drops: tuple[DropView, ...]
    counters: RunCounters
    scheduler: dict[str, Any] = field(default_factory=dict)
    blocked_cells: tuple[int, ...] = ()
    held_tasks: tuple[int, ...] = ()  # released tasks an allocator holds back (the operator's hold), by id

    @property
    def finished(self) -> bool:
        return self.done == self.total
