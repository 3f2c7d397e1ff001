"""The LifelongPlanner interface the simulator calls whenever robots get new goals (docs/design.md §3)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

from mrsched.types import Cell, Deadline, Status
from mrsched.world.grid import Grid


@dataclass
class PlanRequest:
    """Plan the moving robots from where they are now.

    ``starts``/``goals`` cover every moving robot; ``changed`` are those whose goal is new (or who must
    replan, e.g. to break a deadlock); ``current`` holds the other moving robots' remaining paths
    (``current[r][0] == starts[r]``). ``obstacles`` are cells of stationary robots: blocked for all time.
    ``keep_valid``: plan incrementally (see :meth:`LifelongPlanner.incremental`): keep the ``current`` paths
    that are still valid and plan only the other robots, against them.
    ``moving_into``: robots caught between two cells by a continuous-time executor (the kinematic one), each
    with the cell it is driving into; ``starts`` still gives the cell it left. Optional: a planner that ignores
    it plans such a robot from ``starts`` (the robot then turns back); one that uses it (``pibt``) plans from
    the cell it enters and returns a path ``[starts[r], moving_into[r], …]``.
    """

    grid: Grid
    t: int
    starts: dict[int, Cell]
    goals: dict[int, Cell]
    changed: set[int]
    current: dict[int, list[Cell]]
    obstacles: frozenset[Cell]
    deadline: Deadline = field(default_factory=Deadline)
    keep_valid: bool = False
    moving_into: dict[int, Cell] = field(default_factory=dict)


@dataclass
class PlanResult:
    """New paths (``path[0]`` is the start; the robot stays at ``path[-1]`` afterwards)."""

    paths: dict[int, list[Cell]]
    status: Status = Status.SOLVED
    fallback: bool = False  # True when the deadline or budget forced the documented fallback
    expanded: int = 0
    #: How many robots needed a new route in this call: a new goal, or a ``current`` path that could not be kept
    #: (through a broken robot or a blocked cell, or no longer fitting the others). ``None``: ``len(changed)``.
    planned: int | None = None


class LifelongPlanner(ABC):
    """A planner for lifelong use in the simulator; implementations are registered by name."""

    name: str = "base"
    coordinated: bool = True  # False: robots plan alone and conflicts are resolved at execution
    replan_every: int = 0  # k >= 1: also called for every moving robot every k steps (windowed: pibt, wecbs)

    def incremental(self, uncertain: bool) -> bool:
        """Whether the simulator should ask for incremental plans (``PlanRequest.keep_valid``); ``uncertain``: the
        run has delays or faults. No by default: every call plans as the planner always does."""
        return False

    @abstractmethod
    def plan(self, req: PlanRequest) -> PlanResult:
        """Return paths for (at least) every robot in ``req.changed``; coordinated planners return all."""
