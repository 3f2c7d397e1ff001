"""Bounded repair of an incremental lifelong plan: a joint search over the robots left without a route and the
robots in their way, against the reserved paths of all the others.

When an incremental call (``replan="changed"``, planning/planners.py) keeps the still-valid paths and inserts the
other robots one at a time, a robot can be left without a route: its only way to its goal is closed by a path
kept or inserted before it (a robot resting on the cell in front of its goal, a robot that must pass it in a
dead-end aisle). Re-planning every moving robot jointly to fix that is what ran out of budget at 200 robots
(docs/results/scale-closed-ecbs/README.md). :func:`repair` instead re-plans a small *group*: the waiting robots
and the robots whose reserved paths cross their shortest routes, by the same conflict-based search (ECBS(w), or
CBS) on which the others' paths are hard reservations (:class:`Reservations`: vertex, swap and resting
constraints on every agent of the group). The group grows by the robots in the way of its members' routes while
the search fails, up to ``rounds`` searches and ``max_group`` robots. Every search is bounded by node and
expansion budgets, never by the clock alone, so a run stays deterministic.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from mrsched.planning.cbs import CBS
from mrsched.planning.ecbs import ECBS
from mrsched.planning.highlevel import HighLevel
from mrsched.planning.lowlevel import astar
from mrsched.planning.space import INF, AgentSpace, Constraints, Domain
from mrsched.types import Cell, Deadline, Status


class Reservations:
    """The space-time cells of fixed paths (each robot rests at its last cell afterwards), as the constraints
    an agent planned against them must obey: ``vertex`` (``t * n + cell`` for every step but the last), ``edge``
    (the reverse of every move: no swap), ``hold`` (cell -> the time from which a path rests there), and what an
    :class:`AgentSpace` derives from them: ``cell_latest`` (per cell the latest time a path is there, resting
    apart) and ``latest`` (the latest time of any vertex or edge reservation). Paths are added one at a time
    (:meth:`add`: prioritized planning's growing reservation table), a path's keys made with numpy."""

    __slots__ = ("n", "vertex", "edge", "hold", "cell_latest", "latest")

    def __init__(self, n: int, paths: Iterable[list[Cell]] = ()) -> None:
        self.n = n
        self.vertex: set[int] = set()
        self.edge: set[int] = set()
        self.hold: dict[Cell, int] = {}
        self.cell_latest = np.full(n, -1, dtype=np.int64)
        self.latest = 0
        for p in paths:
            self.add(p)

    def add(self, p: list[Cell]) -> None:
        n, last = self.n, len(p) - 1
        self.hold[p[last]] = min(last, self.hold.get(p[last], INF))
        if not last:
            return
        cells = np.asarray(p, dtype=np.int64)
        ts = np.arange(last + 1, dtype=np.int64)
        self.vertex.update((ts[:last] * n + cells[:last]).tolist())
        np.maximum.at(self.cell_latest, cells[:last], ts[:last])
        moved = np.flatnonzero(cells[1:] != cells[:-1]) + 1  # the times of the moves, each a move t-1 -> t
        self.edge.update(((moved * n + cells[moved]) * n + cells[moved - 1]).tolist())
        top = last if p[last] != p[last - 1] else last - 1
        if top > self.latest:
            self.latest = top

    def constraints(self, node: Constraints, space: AgentSpace) -> Constraints:
        """``node``'s constraints (a search node's, whose times ``space`` derived) with these reservations added."""
        bf = dict(self.hold)
        for c, t in node.block_from.items():
            bf[c] = min(t, bf.get(c, INF))
        out = Constraints(node.vertex | self.vertex, node.edge | self.edge, bf, node.min_arrival)  # type: ignore[arg-type]
        g = space.goal
        gmin = INF if g in self.hold or space.goal_min_t >= INF else max(space.goal_min_t, int(self.cell_latest[g]) + 1)
        t_static = max(space.t_static, self.latest + 1, max(self.hold.values(), default=0) + 1)
        return out.assume_times(self.n, g, gmin, t_static)


class _Reserved:
    """A conflict-based search whose agents are all planned against :class:`Reservations` (the Python high
    level: the native one takes no reservations).

    Each low-level call plans against its node's constraints merged with the reservations: a set as large as
    every reserved path (some 50,000 keys at 200 robots), made for the call and not kept with the node, so memory
    does not grow with the nodes; the last few are kept, as a node's agent is often planned twice in a row."""

    MERGED_KEPT = 8
    dom: Domain
    starts: list[Cell]
    goals: list[Cell]
    reserved: Reservations
    _merged: dict[tuple[int, int], tuple[Constraints, AgentSpace]]

    def _space(self, i: int, cons: Constraints) -> AgentSpace:
        key = (i, id(cons))
        hit = self._merged.get(key)
        if hit is not None and hit[0] is cons:
            return hit[1]
        plain = AgentSpace(self.dom, self.starts[i], self.goals[i], cons)
        space = AgentSpace(self.dom, self.starts[i], self.goals[i], self.reserved.constraints(cons, plain))
        if len(self._merged) >= self.MERGED_KEPT:
            self._merged.clear()
        self._merged[key] = (cons, space)
        return space

    def native_refusal(self) -> str | None:
        return "reservations: the native high level plans against none"


class ReservedECBS(_Reserved, ECBS):
    """ECBS(w) over a group of robots, every agent against the reserved paths of the others."""

    def __init__(self, dom: Domain, starts: list[Cell], goals: list[Cell], reserved: Reservations,
                 **options: Any) -> None:
        super().__init__(dom, starts, goals, **options)
        self.reserved = reserved
        self._merged = {}


class ReservedCBS(_Reserved, CBS):
    """CBS over a group of robots, every agent against the reserved paths of the others."""

    def __init__(self, dom: Domain, starts: list[Cell], goals: list[Cell], reserved: Reservations,
                 **options: Any) -> None:
        super().__init__(dom, starts, goals, **options)
        self.reserved = reserved
        self._merged = {}


@dataclass
class RepairResult:
    """What :func:`repair` did: the new paths of the group (``None``: every search failed), the group, the
    searches run, the low-level expansions spent and the last search's status."""

    paths: dict[int, list[Cell]] | None
    group: list[int]
    searches: int
    expanded: int
    status: Status


def in_the_way(dom: Domain, r: int, start: Cell, goal: Cell, paths: Mapping[int, list[Cell]],
               max_expansions: int) -> tuple[set[int], int]:
    """The robots whose paths in ``paths`` conflict with ``r``'s shortest route from ``start`` to ``goal``
    (ignoring every robot): the same cell at the same time (a path rests at its end), a swap, or ``r`` resting at
    its goal where a path passes later; and the expansions the route took. Empty if ``r`` has no route at all."""
    res = astar(AgentSpace(dom, start, goal), None, max_expansions)
    p = res.path
    if p is None:
        return set(), res.expanded
    end = len(p) - 1
    mine = np.asarray(p, dtype=np.int64)
    out: set[int] = set()
    for o, q in paths.items():
        if o == r:
            continue
        horizon = max(end, len(q) - 1) + 1
        a = np.concatenate([mine, np.full(horizon - len(p), p[-1], dtype=np.int64)])
        b = np.asarray(q + [q[-1]] * (horizon - len(q)), dtype=np.int64)
        if (a == b).any() or ((a[1:] == b[:-1]) & (a[:-1] == b[1:])).any():
            out.add(o)
    return out, res.expanded


def repair(
    dom: Domain,
    starts: Mapping[int, Cell],
    goals: Mapping[int, Cell],
    paths: Mapping[int, list[Cell]],
    waiting: list[int],
    *,
    w: float | None,
    max_nodes: int,
    max_expansions: int,
    deadline: Deadline,
    rounds: int = 3,
    max_group: int = 32,
) -> RepairResult:
    """Re-plan the ``waiting`` robots and the robots in their way jointly, against the other ``paths``.

    ``paths`` holds a path for every robot (the waiting ones' a one-cell wait). Round ``k`` searches the group
    (ECBS(``w``), or CBS for ``w=None``, each within ``max_nodes`` nodes and ``max_expansions`` expansions); if
    it fails, the robots in the way of the group's members join it. Returns the group's new paths, conflict-free
    with the others' by construction, or ``None`` after ``rounds`` failed searches or a group over ``max_group``.
    """
    group = set(waiting)
    frontier = set(waiting)
    searches = expanded = 0
    status = Status.INCOMPLETE
    for k in range(rounds):
        grown: set[int] = set()
        for r in sorted(frontier):
            way, spent = in_the_way(dom, r, starts[r], goals[r], paths, max_expansions)
            grown |= way
            expanded += spent
        frontier = grown - group
        if k and not frontier:
            break  # nobody new is in the way: the same group would be the same failed search
        group |= frontier
        if len(group) > max_group or deadline.expired():
            break
        members = sorted(group)
        reserved = Reservations(dom.n, (p for r, p in paths.items() if r not in group))
        cls: type[HighLevel] = ReservedCBS if w is None else ReservedECBS
        extra: dict[str, Any] = {} if w is None else {"w": w}
        search = cls(dom, [starts[r] for r in members], [goals[r] for r in members], reserved,  # type: ignore[call-arg]
                     deadline=deadline, max_nodes=max_nodes, max_expansions=max_expansions, **extra)
        res = search.solve()
        searches += 1
        expanded += res.low_level_expanded
        status = res.status
        if res.status is Status.SOLVED and res.paths is not None:
            return RepairResult(dict(zip(members, res.paths, strict=True)), members, searches, expanded, status)
    return RepairResult(None, sorted(group), searches, expanded, status)
