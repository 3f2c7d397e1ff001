"""Allocation: the sequential single-item auction of docs/design.md §4 behind the Allocator interface."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

from mrsched.errors import InputError
from mrsched.types import Task


@dataclass(frozen=True)
class Bidder:
    """What a robot tells the auctioneer: its group, when it will be free and where, and its queue length."""

    robot: int
    group: int
    free_at_s: float  # estimated time it finishes everything already allocated to it
    free_cell: int  # where it will be then
    load: int  # tasks allocated and not yet done


class Allocator(ABC):
    """Chooses the robot that gets a new task; bids never depend on the drop-point scheduler."""

    name = "base"

    @abstractmethod
    def allocate(self, task: Task, bidders: Sequence[Bidder], t: float) -> tuple[int, float]:
        """Return ``(robot, bid)`` for ``task`` among ``bidders`` (all of the task's group)."""


class SequentialAuction(Allocator):
    """Each robot of the task's group bids its estimated completion time; lowest wins, ties: lower load, id.

    bid = free_at + d(free_cell, P_i) + load time + d(P_i, D_j) + service time − now, distances from BFS tables.
    """

    name = "auction"

    def __init__(self, travel_s, load_time_s: int, service_time_s: int) -> None:
        # travel_s(cell, pickup, drop) -> (seconds to the robot's loading cell, seconds from there to the drop)
        self.travel_s = travel_s
        self.load_time_s = load_time_s
        self.service_time_s = service_time_s

    def bid(self, b: Bidder, task: Task, t: float) -> float:
        to_pickup, to_drop = self.travel_s(b.robot, b.free_cell, task.pickup, task.drop)
        start = max(b.free_at_s, t)
        return start + to_pickup + self.load_time_s + to_drop + self.service_time_s - t

    def allocate(self, task: Task, bidders: Sequence[Bidder], t: float) -> tuple[int, float]:
        if not bidders:
            raise InputError(f"no robot can carry task {task.id} from pickup point {task.pickup + 1}")
        best = min(bidders, key=lambda b: (self.bid(b, task, t), b.load, b.robot))
        return best.robot, self.bid(best, task, t)


ALLOCATORS = {"auction": SequentialAuction}
