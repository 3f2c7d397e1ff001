"""Robust execution of a coordinated joint plan: an action dependency graph (Hönig et al., "Persistent and
Robust Execution of MAPF Schedules in Warehouses", RA-L 2019).

A joint plan gives every robot a path whose index ``i`` is planned for time ``i`` after the plan was made. The
graph keeps the plan's order of visits to each cell: a robot may enter a cell only after every robot planned
to be there earlier has left it (or leaves it in the same step, as a follower). Late robots (delays, slow
robots) then only make others wait, never collide or deadlock: the order is the plan's, which is acyclic.

The visits are kept as flat arrays sorted by (cell, first index, robot), built with numpy in one pass over the
concatenated paths (a joint plan of 200 robots across a warehouse has tens of thousands of visits, and a plan is
made at almost every step): visit ``k`` is robot ``robot[k]`` in its cell from path index ``first[k]`` until it
leaves at ``leave[k]``, and cell ``c``'s visits are ``offsets[c] .. offsets[c + 1]``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class DependencyGraph:
    """Per cell, the planned visits in time order, for the robots of one joint plan."""

    __slots__ = ("robots", "_off", "_first", "_robot", "_leave", "_cells")

    def __init__(self, paths: dict[int, Sequence[int]]) -> None:
        self.robots = frozenset(paths)
        rows = [(r, p) for r, p in paths.items() if len(p)]
        if not rows:
            self._off: list[int] = [0]
            self._first: list[int] = []
            self._robot: list[int] = []
            self._leave: list[int] = []
            self._cells = 0
            return
        lens = np.fromiter((len(p) for _, p in rows), dtype=np.int64, count=len(rows))
        cells = np.concatenate([np.asarray(p, dtype=np.int64) for _, p in rows])
        robot = np.repeat(np.fromiter((r for r, _ in rows), dtype=np.int64, count=len(rows)), lens)
        ends = np.cumsum(lens)
        begins = ends - lens
        index = np.arange(len(cells), dtype=np.int64) - np.repeat(begins, lens)  # the path index of each entry
        new_run = np.ones(len(cells), dtype=bool)  # a visit starts where the cell or the robot changes
        new_run[1:] = (cells[1:] != cells[:-1]) | (index[1:] == 0)
        starts = np.flatnonzero(new_run)
        nxt = np.empty(len(starts), dtype=np.int64)  # where the visit ends: the next visit, or the path's end
        nxt[:-1] = starts[1:]
        nxt[-1] = len(cells)
        run_robot_end = np.repeat(ends, lens)[starts]
        stop = np.minimum(nxt, run_robot_end)
        v_cell, v_robot, v_first = cells[starts], robot[starts], index[starts]
        v_leave = v_first + (stop - starts)
        order = np.lexsort((v_robot, v_first, v_cell))
        v_cell = v_cell[order]
        size = int(v_cell[-1]) + 1
        self._cells = size
        self._off = np.searchsorted(v_cell, np.arange(size + 1), side="left").tolist()
        self._first = v_first[order].tolist()
        self._robot = v_robot[order].tolist()
        self._leave = v_leave[order].tolist()

    def visits(self, cell: int) -> list[tuple[int, int, int]]:
        """The planned visits of ``cell`` in time order: ``(robot, first, leave)``, robot ``robot`` is planned
        there from path index ``first`` until it leaves at index ``leave`` (``leave`` = len(path): it stays)."""
        if not 0 <= cell < self._cells:
            return []
        return [(self._robot[k], self._first[k], self._leave[k]) for k in range(self._off[cell], self._off[cell + 1])]

    def blockers(self, r: int, index: int, cell: int, pidx: Sequence[int]) -> list[tuple[int, int]]:
        """The earlier visitors of ``cell`` that robot ``r`` (entering it at path index ``index``) must wait
        for: ``(robot, leave index)`` pairs of those who have not yet left it."""
        out: list[tuple[int, int]] = []
        if not 0 <= cell < self._cells:
            return out
        first, robot, leave = self._first, self._robot, self._leave
        for k in range(self._off[cell], self._off[cell + 1]):
            if first[k] >= index:
                break
            o = robot[k]
            if o != r and pidx[o] < leave[k]:
                out.append((o, leave[k]))
        return out


def allowed_moves(graph: DependencyGraph, want: Sequence[int], pidx: Sequence[int]) -> list[bool]:
    """Which robots with a wanted move (``want[r] >= 0``, entering path index ``pidx[r] + 1``) the graph lets go.

    A blocker that itself moves out this step (to its ``leave`` index) does not block: followers move with it.
    """
    n = len(want)
    ok = [want[r] >= 0 for r in range(n)]
    deps: dict[int, list[int]] = {}
    robots = graph.robots
    blockers = graph.blockers
    for r in range(n):
        if not ok[r] or r not in robots:
            continue
        bl = blockers(r, pidx[r] + 1, want[r], pidx)
        if not bl:
            continue
        if any(leave > pidx[o] + 1 for o, leave in bl):  # it has not reached the cell's exit yet
            ok[r] = False
        else:
            deps[r] = [o for o, _ in bl]  # blockers that must move out this very step
    changed = True
    while changed:
        changed = False
        for r, os in deps.items():
            if ok[r] and not all(ok[o] for o in os):
                ok[r] = False
                changed = True
    return ok
