"""Plain data shared by every module.

Coordinates, stated once: a grid cell is a flat ``int`` index ``cell = row * width + col``.
``(row, col)`` is used only at the edges (map files, drawing); MovingAI ``(x, y)`` is ``(col, row)``.
Time is in integer simulation steps of one second unless a field says otherwise.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import StrEnum

Cell = int
Path = list[Cell]


class Status(StrEnum):
    """Outcome of a planner call: never an empty list in place of a reason; one status per limit."""

    SOLVED = "solved"
    TIMEOUT = "timeout"  # the wall-clock deadline passed
    INFEASIBLE = "infeasible"  # proved: no plan exists
    NODE_BUDGET = "node_budget"  # the high-level node budget (max_nodes) ran out
    EXPANSION_BUDGET = "expansion_budget"  # the low-level expansion budget (max_expansions) ran out
    MEMORY = "memory"  # the resident-memory guard (max_memory_mb) fired
    INCOMPLETE = "incomplete"  # an incomplete method gave up without proof (e.g. prioritized planning)

    @property
    def limited(self) -> bool:
        """Whether a limit (time, budget, memory) ended the search, as opposed to a verdict."""
        return self in _LIMITS


_LIMITS = frozenset({Status.TIMEOUT, Status.NODE_BUDGET, Status.EXPANSION_BUDGET, Status.MEMORY})


@dataclass
class Deadline:
    """A wall-clock deadline passed to planners (``seconds=None`` means no limit)."""

    seconds: float | None = None
    start: float = field(default_factory=time.perf_counter)

    def expired(self) -> bool:
        return self.seconds is not None and time.perf_counter() - self.start >= self.seconds

    def remaining(self) -> float:
        if self.seconds is None:
            return float("inf")
        return max(0.0, self.seconds - (time.perf_counter() - self.start))


@dataclass(frozen=True)
class Task:
    """A pickup-dispatch task <P_i, D_j>: carry a load from pickup point i to drop point j."""

    id: int
    created_s: float
    pickup: int  # index i of P_i (0-based); the group Ψ_i that can carry it has the same index
    drop: int  # index j of D_j (0-based)


@dataclass
class TaskRecord:
    """Every timestamp of one task's life (seconds); ``None`` until the event happens."""

    id: int
    created_s: float
    pickup: int
    drop: int
    group: int
    robot: int = -1
    allocated_s: float | None = None
    start_s: float | None = None  # robot starts driving to the pickup point
    pickup_arrival_s: float | None = None
    loaded_s: float | None = None
    bay_granted_s: float | None = None  # a waiting-bay cell was free for it (it holds at its loading cell till then)
    drop_arrival_s: float | None = None  # arrival in the drop point's waiting bay
    transfer_start_s: float | None = None
    transfer_end_s: float | None = None
    p_pickup: float = 0.0  # true generation probability of the pickup point (for DAPI only)
    p_task: float = 0.0  # p_i * q_ij
    reallocations: int = 0  # times it went back to the auction (a robot broke down, or the operator moved it)
    fault_wait_s: float = 0.0  # seconds its robot or drop point was held up by a fault while it was on it

    @property
    def waiting_s(self) -> float:
        return self.transfer_start_s - self.drop_arrival_s  # type: ignore[operator]

    @property
    def completion_s(self) -> float:
        return self.transfer_end_s - self.created_s  # type: ignore[operator]

    @property
    def done(self) -> bool:
        return self.transfer_end_s is not None
