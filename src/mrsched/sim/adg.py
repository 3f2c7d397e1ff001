"""Robust execution of a coordinated joint plan: an action dependency graph (Hönig et al., "Persistent and
Robust Execution of MAPF Schedules in Warehouses", RA-L 2019).

A joint plan gives every robot a path whose index ``i`` is planned for time ``i`` after the plan was made. The
graph keeps the plan's order of visits to each cell: a robot may enter a cell only after every robot planned
to be there earlier has left it (or leaves it in the same step, as a follower). Late robots (delays, slow
robots) then only make others wait, never collide or deadlock: the order is the plan's, which is acyclic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Visit:
    """Robot ``robot`` is planned in a cell from path index ``first`` until it leaves at index ``leave``
    (``leave`` = len(path): it stays there at the end of its path)."""

    robot: int
    first: int
    leave: int


class DependencyGraph:
    """Per cell, the planned visits in time order, for the robots of one joint plan."""

    def __init__(self, paths: dict[int, Sequence[int]]) -> None:
        self.visits: dict[int, list[Visit]] = {}
        for r, p in paths.items():
            i = 0
            while i < len(p):
                j = i
                while j + 1 < len(p) and p[j + 1] == p[i]:
                    j += 1
                self.visits.setdefault(p[i], []).append(Visit(r, i, j + 1))
                i = j + 1
        for vs in self.visits.values():
            vs.sort(key=lambda v: (v.first, v.robot))
        self.robots = frozenset(paths)

    def blockers(self, r: int, index: int, cell: int, pidx: Sequence[int]) -> list[tuple[int, int]]:
        """The earlier visitors of ``cell`` that robot ``r`` (entering it at path index ``index``) must wait
        for: ``(robot, leave index)`` pairs of those who have not yet left it."""
        out = []
        for v in self.visits.get(cell, ()):
            if v.first >= index:
                break
            if v.robot != r and pidx[v.robot] < v.leave:
                out.append((v.robot, v.leave))
        return out


def allowed_moves(graph: DependencyGraph, want: Sequence[int], pidx: Sequence[int]) -> list[bool]:
    """Which robots with a wanted move (``want[r] >= 0``, entering path index ``pidx[r] + 1``) the graph lets go.

    A blocker that itself moves out this step (to its ``leave`` index) does not block: followers move with it.
    """
    n = len(want)
    ok = [want[r] >= 0 for r in range(n)]
    deps: dict[int, list[tuple[int, int]]] = {}
    for r in range(n):
        if not ok[r]:
            continue
        if r not in graph.robots:
            continue
        bl = graph.blockers(r, pidx[r] + 1, want[r], pidx)
        if any(leave > pidx[o] + 1 for o, leave in bl):  # it has not reached the cell's exit yet
            ok[r] = False
        elif bl:
            deps[r] = [o for o, _ in bl]  # blockers that must move out this very step
    changed = True
    while changed:
        changed = False
        for r, os in deps.items():
            if ok[r] and not all(ok[o] for o in os):
                ok[r] = False
                changed = True
    return ok
