"""ECBS(w), bounded-suboptimal conflict-based search (Barer, Sharon, Stern & Felner 2014).

Focal search at both levels: the high level's FOCAL holds the nodes with ``cost <= w * LB``, where ``LB`` is
the minimum lower bound over OPEN, ordered by number of conflicts; the low level is focal A* returning its
own true lower bound (min f over its OPEN). The parts shared with CBS are in :mod:`mrsched.planning.highlevel`.
ECBS takes no conflict prioritisation, bypass or CG heuristic (they are CBS's, built on optimal MDDs): passing
them is refused, not ignored.
"""

from __future__ import annotations

import math
from heapq import heappop, heappush

from mrsched.planning.conflicts import TARGET
from mrsched.planning.highlevel import HighLevel, MAPFResult, Node
from mrsched.planning.lowlevel import ConflictTable, SearchResult, focal_astar
from mrsched.planning.space import AgentSpace, Domain
from mrsched.types import Cell, Deadline, Status


class ECBS(HighLevel):
    """ECBS(w): the sum of costs of the plan found is at most ``w`` times the optimum."""

    def __init__(
        self,
        dom: Domain,
        starts: list[Cell],
        goals: list[Cell],
        *,
        w: float = 1.5,
        deadline: Deadline | None = None,
        max_nodes: int = 200_000,
        max_expansions: int = 20_000_000,
        target_reasoning: bool = True,
        max_memory_mb: float = 1536.0,
    ) -> None:
        if not (isinstance(w, int | float) and math.isfinite(w) and w >= 1.0):
            raise ValueError(f"suboptimality bound w must be >= 1, got {w}")
        super().__init__(dom, starts, goals, deadline=deadline, max_nodes=max_nodes, max_expansions=max_expansions,
                         target_reasoning=target_reasoning, max_memory_mb=max_memory_mb)
        self.w = float(w)

    def _plan(self, space: AgentSpace, cat: ConflictTable, budget: int) -> SearchResult:
        return focal_astar(space, self.w, cat, budget, self.deadline)

    def _search(self, root: Node, t0: float) -> MAPFResult:
        w = self.w
        open_heap: list[tuple[int, int]] = [(root.lb, root.id)]
        nodes: dict[int, Node] = {root.id: root}
        focal: list[tuple[int, int, int]] = []
        in_focal: set[int] = set()
        lb_min = root.lb

        def admit(bound: float) -> None:
            for nid, nd in nodes.items():
                if nid not in in_focal and nd.cost <= bound:
                    in_focal.add(nid)
                    heappush(focal, (len(nd.conflicts), nd.cost, nid))

        admit(w * lb_min)
        while nodes:
            while open_heap[0][1] not in nodes:
                heappop(open_heap)
            if open_heap[0][0] > lb_min:
                lb_min = open_heap[0][0]
                admit(w * lb_min)
            self._lb_on_stop = float(lb_min)
            _nc, _cost, nid = heappop(focal)
            node = nodes.pop(nid)
            in_focal.discard(nid)
            if not node.conflicts:
                self.expanded += 1
                return self._result(Status.SOLVED, node.paths, float(lb_min), t0)
            self._check_limits()
            self.expanded += 1
            c = min(node.conflicts, key=lambda x: (x[3], x[0] != TARGET))
            cat = self._cat(node.paths)
            for br in self._branches(c):
                ch = self._child(node, br, cat)
                if ch is None:
                    continue
                nodes[ch.id] = ch
                heappush(open_heap, (ch.lb, ch.id))
                if ch.cost <= w * lb_min:
                    in_focal.add(ch.id)
                    heappush(focal, (len(ch.conflicts), ch.cost, ch.id))
            if not nodes:
                break
            while open_heap[0][1] not in nodes:
                heappop(open_heap)
            new_lb = open_heap[0][0]
            if new_lb != lb_min:
                lb_min = new_lb
                admit(w * lb_min)
        return self._result(Status.INFEASIBLE, None, 0.0, t0, "every branch is infeasible")
