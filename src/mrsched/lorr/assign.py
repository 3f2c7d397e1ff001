"""Which free robot takes which open task (LoRR's scheduler question), behind ``Assigner``.

All of them leave a robot's task alone once given (the kit's default does the same), and give tasks only to
free robots from the open tasks nobody holds. Cost of robot r for task k: dist(r, first errand) + the task's
own length (dist between consecutive errands), from the shared distance cache.

- ``greedy``: the start kit default's rule: each free robot in turn takes the task of least cost.
- ``hungarian``: one batch assignment of free robots to open tasks minimising the summed cost
  (``scipy.optimize.linear_sum_assignment``).
- ``auction``: our sequential single-item auction (``mrsched.tasks.allocation.SequentialAuction``): tasks in
  reveal order, each to the free robot with the lowest bid. One Python bid per (task, robot): a small-fleet
  option.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from mrsched.errors import InputError
from mrsched.lorr.distances import UNREACHABLE, DistanceCache
from mrsched.lorr.grid import Grid
from mrsched.lorr.taskpool import TaskPool
from mrsched.tasks.allocation import Bidder, SequentialAuction
from mrsched.types import Task

_INF = np.int64(1) << 40


class _Base:
    name = "base"
    chunk = 512  # greedy: robots whose cost rows are held at once (10,000 x 15,000 costs never sit in memory)

    def __init__(self, grid: Grid, cache: DistanceCache) -> None:
        self.grid = grid
        self.cache = cache
        self._length: dict[int, int] = {}  # task id -> steps between its errands

    def length(self, pool: TaskPool, k: int) -> int:
        if k not in self._length:
            nodes = self.grid.nodes(pool.open[k].errands)
            total = 0
            for a, b in zip(nodes[:-1], nodes[1:], strict=True):
                total += int(self.cache.table(int(a))[b])
            self._length[k] = total
        return self._length[k]

    def candidates(self, pool: TaskPool) -> tuple[np.ndarray, np.ndarray]:
        """(free robots, open tasks nobody holds), both ascending."""
        free = np.flatnonzero(pool.assignment < 0)
        held = set(pool.assignment[pool.assignment >= 0].tolist())
        tasks = np.array([k for k in pool.open if k not in held], dtype=np.int64)
        return free, np.sort(tasks)

    def costs(self, pool: TaskPool, robots: np.ndarray, tasks: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        """Cost matrix (robots x tasks), int64; unreachable pairs get a huge cost."""
        first = self.grid.nodes([pool.open[int(k)].errands[0] for k in tasks])
        slots = self.cache.slots(first)
        tab = self.cache.tables
        flat = (slots * np.int64(tab.shape[1]))[None, :] + nodes[robots][:, None]  # one gather: half the time
        d = np.take(tab.reshape(-1), flat).astype(np.int64)
        d[d >= UNREACHABLE] = _INF
        lengths = np.array([self.length(pool, int(k)) for k in tasks], dtype=np.int64)
        return d + lengths[None, :]

    def forget(self, pool: TaskPool) -> None:
        if len(self._length) > 4 * max(1, len(pool.open)):
            self._length = {k: v for k, v in self._length.items() if k in pool.open}

    def propose(self, pool: TaskPool, nodes: np.ndarray, t: int) -> np.ndarray:
        proposal = pool.assignment.copy()
        robots, tasks = self.candidates(pool)
        if robots.size and tasks.size:
            for r, k in self.match(pool, robots, tasks, nodes, t):
                proposal[r] = k
        self.forget(pool)
        return proposal

    def match(self, pool, robots, tasks, nodes, t):  # pragma: no cover - overridden
        raise NotImplementedError


class Greedy(_Base):
    name = "greedy"

    def match(self, pool: TaskPool, robots: np.ndarray, tasks: np.ndarray, nodes: np.ndarray, t: int):
        out = []
        taken = np.zeros(tasks.size, dtype=bool)
        for lo in range(0, robots.size, self.chunk):
            part = robots[lo:lo + self.chunk]
            cost = self.costs(pool, part, tasks, nodes)
            for row, r in enumerate(part.tolist()):
                line = cost[row]
                line[taken] = _INF
                col = int(np.argmin(line))
                if line[col] >= _INF:
                    continue
                out.append((r, int(tasks[col])))
                taken[col] = True
        return out


BATCH_LIMIT = 2_000_000  # robot x task pairs above which a batch assignment step falls back to greedy
PRUNE_ABOVE = 250_000  # robot x task pairs above which the assignment sees only each robot's cheapest tasks
PRUNE_K = 48  # how many: the union of every robot's PRUNE_K cheapest tasks (exact if PRUNE_K >= robots)


def assign(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Min-cost assignment of rows to columns (``linear_sum_assignment``); above ``PRUNE_ABOVE`` entries it is
    solved over the union of each row's ``PRUNE_K`` cheapest columns only (more per row until the union has at least
    twice as many columns as rows, so every row is still assigned).

    Exact while ``PRUNE_K`` >= rows: an optimal assignment gives every row one of its ``rows`` cheapest columns (if
    a row had another, one of those is free, and taking it costs no more). Beyond that it is a close approximation
    that cuts the solver's work by the share of columns dropped (thousands of open tasks, a few hundred robots)."""
    m, n = cost.shape
    k = PRUNE_K
    while m * n > PRUNE_ABOVE and k < min(m, n):
        keep = np.unique(np.argpartition(cost, k - 1, axis=1)[:, :k])
        if keep.size >= min(n, 2 * m):  # room for every row (robots crowding the same few tasks: widen)
            rows, cols = linear_sum_assignment(cost[:, keep])
            return rows, keep[cols]
        k *= 2
    return linear_sum_assignment(cost)


class Hungarian(_Base):
    name = "hungarian"
    rematch = False  # also re-deal the tasks robots hold but have not opened
    keep_bonus = 2  # a robot keeps its unopened task unless another deal saves more than this many steps

    def candidates(self, pool: TaskPool) -> tuple[np.ndarray, np.ndarray]:
        if not self.rematch:
            return super().candidates(pool)
        held = pool.assignment
        movable = np.array([k < 0 or pool.open[int(k)].next_errand == 0 for k in held.tolist()], dtype=bool)
        robots = np.flatnonzero(movable)
        tasks = np.array(sorted(k for k, task in pool.open.items() if task.next_errand == 0), dtype=np.int64)
        return robots, tasks

    def propose(self, pool: TaskPool, nodes: np.ndarray, t: int) -> np.ndarray:
        if not self.rematch:
            return super().propose(pool, nodes, t)
        proposal = pool.assignment.copy()
        robots, tasks = self.candidates(pool)
        if robots.size * tasks.size > BATCH_LIMIT:  # too big to re-deal this step: only the free robots
            robots, tasks = _Base.candidates(self, pool)
            if robots.size and tasks.size:
                for r, k in self.match(pool, robots, tasks, nodes, t):
                    proposal[r] = k
            self.forget(pool)
            return proposal
        if robots.size and tasks.size:
            cost = self.costs(pool, robots, tasks, nodes)
            col_of = {int(k): j for j, k in enumerate(tasks.tolist())}
            for i, r in enumerate(robots.tolist()):
                k = int(pool.assignment[r])
                if k >= 0:
                    cost[i, col_of[k]] -= self.keep_bonus
            proposal[robots] = -1
            rows, cols = assign(cost)
            for i, j in zip(rows, cols, strict=True):
                if cost[i, j] < _INF // 2:
                    proposal[robots[i]] = tasks[j]
        self.forget(pool)
        return proposal

    def match(self, pool: TaskPool, robots: np.ndarray, tasks: np.ndarray, nodes: np.ndarray, t: int):
        if robots.size * tasks.size > BATCH_LIMIT:  # e.g. step 0 of a 4,000-robot problem
            return Greedy.match(self, pool, robots, tasks, nodes, t)
        cost = self.costs(pool, robots, tasks, nodes)
        rows, cols = assign(cost)
        return [(int(robots[i]), int(tasks[j])) for i, j in zip(rows, cols, strict=True) if cost[i, j] < _INF]


class Auction(_Base):
    name = "auction"

    def match(self, pool: TaskPool, robots: np.ndarray, tasks: np.ndarray, nodes: np.ndarray, t: int):
        node_at = {int(r): int(nodes[r]) for r in robots}

        def travel(robot: int, cell: int, pickup: int, drop: int) -> tuple[float, float]:
            d = int(self.cache.table(pickup)[cell])
            return (float(d) if d < UNREACHABLE else float(_INF)), float(self._length[self._task])

        auction = SequentialAuction(travel, load_time_s=0, service_time_s=0)
        bidders = [Bidder(robot=r, group=0, free_at_s=float(t), free_cell=node_at[r], load=0)
                   for r in robots.tolist()]
        out = []
        for k in tasks.tolist():
            if not bidders:
                break
            self._task = k
            self.length(pool, k)
            errands = self.grid.nodes(pool.open[k].errands)
            task = Task(id=k, created_s=float(pool.open[k].revealed), pickup=int(errands[0]),
                        drop=int(errands[-1]))
            robot, bid = auction.allocate(task, bidders, float(t))
            if bid >= _INF:
                continue
            out.append((robot, k))
            bidders = [b for b in bidders if b.robot != robot]
        return out


class Rematch(Hungarian):
    name = "rematch"
    rematch = True


ASSIGNERS = {"greedy": Greedy, "hungarian": Hungarian, "rematch": Rematch, "auction": Auction}


def make_assigner(name: str, grid: Grid, cache: DistanceCache) -> _Base:
    key = str(name).strip().lower()
    if key not in ASSIGNERS:
        raise InputError(f"unknown scheduler {name!r}; valid names: {', '.join(ASSIGNERS)}", where="--assign")
    return ASSIGNERS[key](grid, cache)
