"""Allocation behind the Allocator interface (docs/design.md §4): the sequential single-item auction (default)
and its demand-aware variant, which also counts the waiting expected at the task's drop point."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from mrsched import registry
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


@dataclass(frozen=True)
class DropLoad:
    """What stands between a new arrival and the fixed-base robot at one drop point, at time ``t``.

    ``free_at_s``: when the current transfer ends (``t`` if none); ``queue``: (group, expected arrival in the
    bay) of every robot already in the bay or carrying its current task there.
    """

    free_at_s: float
    queue: tuple[tuple[int, float], ...]


def replay_waits(load: DropLoad, kappa: Sequence[int] | None, service_time_s: float,
                 new: tuple[int, float] | None = None) -> list[tuple[int, float, bool]]:
    """(group, waiting, is_new) of every robot of ``load`` (and ``new`` = (group, arrival)), replaying the drop point.

    Whenever the fixed-base robot is free it serves, of the robots arrived by then, the one whose group ranks
    first in κ (Algorithm 1; FCFS inside a group, the new robot after earlier equals; no κ: FCFS), else it waits
    for the next arrival.
    """
    rank = {g: i for i, g in enumerate(kappa or ())}
    jobs = [(a, g, False) for g, a in load.queue] + ([(new[1], new[0], True)] if new is not None else [])
    jobs.sort(key=lambda j: j[0])
    t, out = load.free_at_s, []
    while jobs:
        t = max(t, jobs[0][0])
        best = min((j for j in jobs if j[0] <= t), key=lambda j: (rank.get(j[1], len(rank)), j[0], j[2]))
        jobs.remove(best)
        out.append((best[1], t - best[0], best[2]))
        t += service_time_s
    return out


def expected_wait(load: DropLoad, group: int, arrival_s: float, kappa: Sequence[int] | None,
                  service_time_s: float) -> float:
    """Waiting of a robot of ``group`` arriving at ``arrival_s`` at a drop point run by Algorithm 1 over ``κ``."""
    return next(w for _, w, is_new in replay_waits(load, kappa, service_time_s, (group, arrival_s)) if is_new)


class DemandAwareAuction(SequentialAuction):
    """The auction whose bid adds the demand-weighted waiting the task adds at its drop point.

    bid = the auction's completion estimate + Σ d̂_g · W over the robots at the task's drop point D_j with the
    task − the same sum without it, replayed under the scheduler's current κ_j (FCFS order for schedulers
    without one). The new robot's own term is d̂_i × its expected waiting; the rest is the delay it causes the
    robots already carrying loads to D_j. d̂_g is the share of allocations that needed group Ψg so far
    (Beta(1, 1)-smoothed: the allocator sees every task's group, never the generator's p).

    Why the others' delay is in the bid: all bidders carry the same task to the same drop point, and a robot's
    waiting falls by at most one second per second it arrives later, so the auction's estimate plus only its
    own d̂_i × waiting (d̂_i ≤ 1) still rises with the arrival time and never changes the winner. What does
    differ between bidders is whom their arrival delays. The paper's future work: "demand-aware multi-robot
    task allocation".
    """

    name = "demand"

    def __init__(self, travel_s, load_time_s: int, service_time_s: int, *, n_groups: int,
                 drop_load: Callable[[int], DropLoad], kappa: Callable[[int], Sequence[int] | None]) -> None:
        super().__init__(travel_s, load_time_s, service_time_s)
        self.drop_load = drop_load
        self.kappa = kappa
        self.counts = [0] * int(n_groups)
        self._load: DropLoad | None = None
        self._kappa: Sequence[int] | None = None
        self._before = 0.0

    def demand(self, group: int) -> float:
        """The smoothed share of allocations so far that needed ``group``."""
        return (self.counts[group] + 1.0) / (sum(self.counts) + len(self.counts))

    def _weighted(self, waits: list[tuple[int, float, bool]]) -> float:
        return sum(self.demand(g) * w for g, w, _ in waits)

    def added_cost(self, task: Task, arrival_s: float) -> float:
        """Σ d̂ · W at the task's drop point with the task arriving at ``arrival_s``, minus without it."""
        if self._load is None:
            return 0.0
        waits = replay_waits(self._load, self._kappa, self.service_time_s, (task.pickup, arrival_s))
        return self._weighted(waits) - self._before

    def bid(self, b: Bidder, task: Task, t: float) -> float:
        base = super().bid(b, task, t)
        return base + self.added_cost(task, t + base - self.service_time_s)  # arrival in the bay

    def allocate(self, task: Task, bidders: Sequence[Bidder], t: float) -> tuple[int, float]:
        self._load, self._kappa = self.drop_load(task.drop), self.kappa(task.drop)
        self._before = self._weighted(replay_waits(self._load, self._kappa, self.service_time_s))
        try:
            robot, bid = super().allocate(task, bidders, t)
        finally:
            self._load = self._kappa = None
        self.counts[task.pickup] += 1
        return robot, bid


registry.register("allocator", "auction", SequentialAuction,
                  doc="sequential single-item auction: lowest estimated completion time wins")
registry.register("allocator", "demand", DemandAwareAuction,
                  doc="the auction plus the demand-weighted waiting the task adds at its drop point")


class _Allocators(Mapping[str, Any]):
    """The registered allocators, name → class (a live, read-only view of the registry); the simulator wires
    them to its state (``sim/feeds.make_allocator``)."""

    def __getitem__(self, name: str) -> Any:
        return registry.factories("allocator")[name]

    def __iter__(self) -> Iterator[str]:
        return iter(registry.names("allocator"))

    def __len__(self) -> int:
        return len(registry.names("allocator"))


ALLOCATORS: Mapping[str, Any] = _Allocators()


def register_allocator(name: str, cls: type[Allocator]) -> None:
    """Register an allocator class; it is built as ``cls(travel_s, load_time_s, service_time_s)``."""
    registry.register("allocator", name, cls)


def check_allocator(name: str) -> str:
    """The registry name for ``name``; ``OptionError`` (field ``allocator``) naming the nearest otherwise."""
    return registry.entry("allocator", name).name


__all__ = ["ALLOCATORS", "Allocator", "Bidder", "DemandAwareAuction", "DropLoad", "SequentialAuction",
           "check_allocator", "expected_wait", "register_allocator", "replay_waits"]
