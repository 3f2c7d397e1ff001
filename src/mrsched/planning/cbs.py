"""Optimal conflict-based search (CBS) with the ICBS improvements, and ``conflict_search``, the one entry point.

CBS: Sharon, Stern, Felner & Sturtevant 2015, "Conflict-based search for optimal multi-agent pathfinding",
with the ICBS improvements of Boyarski et al. 2015 (conflict prioritisation cardinal > semi-cardinal >
non-cardinal via MDDs, and bypassing), the CG heuristic of Felner et al. 2018 (here the size of a maximal
matching of the cardinal conflict graph, a lower bound on its minimum vertex cover, made consistent by
pathmax) and target reasoning of Li et al. 2021 (symmetry reasoning: a target conflict branches on the
finished agent's arrival time, the other branch bars the target cell for ever from that time).
The parts shared with ECBS (nodes, splitting, limits) are in :mod:`mrsched.planning.highlevel`; ECBS is in
:mod:`mrsched.planning.ecbs`.
"""

from __future__ import annotations

from heapq import heappop, heappush
from typing import Any

from mrsched.planning.conflicts import EDGE, TARGET, Conflict
from mrsched.planning.highlevel import HighLevel, MAPFResult, Node
from mrsched.planning.lowlevel import ConflictTable, SearchResult, astar
from mrsched.planning.space import INF, AgentSpace, Domain
from mrsched.types import Cell, Deadline, Status

#: A node's ``h`` when WDG finds a pair of its agents with no joint plan (see :data:`mrsched.planning.wdg.DEAD`).
DEAD = INF


class CBS(HighLevel):
    """Optimal CBS; ``prioritize``, ``bypass``, ``heuristic``, ``target_reasoning`` and ``wdg`` switch the
    improvements (``wdg``, the WDG heuristic of :mod:`mrsched.planning.wdg`, ``corridor``, corridor reasoning
    of :mod:`mrsched.planning.reasoning`, and ``rectangle``, rectangle reasoning of
    :mod:`mrsched.planning.rectangle`, are off unless asked for)."""

    def __init__(
        self,
        dom: Domain,
        starts: list[Cell],
        goals: list[Cell],
        *,
        deadline: Deadline | None = None,
        max_nodes: int = 200_000,
        max_expansions: int = 20_000_000,
        prioritize: bool = True,
        bypass: bool = True,
        heuristic: bool = True,
        target_reasoning: bool = True,
        wdg: bool = False,
        wdg_nodes: int = 100,
        corridor: bool = False,
        rectangle: bool = False,
        max_memory_mb: float = 1536.0,
    ) -> None:
        super().__init__(dom, starts, goals, deadline=deadline, max_nodes=max_nodes, max_expansions=max_expansions,
                         target_reasoning=target_reasoning, max_memory_mb=max_memory_mb)
        self.prioritize = prioritize
        self.bypass = bypass
        self.heuristic = heuristic
        self.corridor = corridor
        self.rectangle = rectangle
        self.memo_infeasible = bool(wdg or corridor or rectangle)
        self.wdg = None
        if wdg:
            from mrsched.planning.wdg import PairWeights

            self.wdg = PairWeights(self, wdg_nodes)

    def _plan(self, space: AgentSpace, cat: ConflictTable, budget: int) -> SearchResult:
        return astar(space, cat, budget, self.deadline)

    # --- conflict classes -----------------------------------------------------------------------
    def _cardinal_side(self, node: Node, agent: int, c: Conflict) -> bool:
        """Whether every optimal path of ``agent`` under its constraints meets conflict ``c`` (its MDD has the
        conflict's cell, or both cells of the move, as singleton levels)."""
        kind, a, _b, t, u, v = c
        if kind == TARGET and agent == a:
            return True  # the finished agent must arrive later than t: its cost grows
        single = self._mdd(node, agent)
        if kind == EDGE:
            x, y = (u, v) if agent == a else (v, u)
            return t < len(single) and single[t - 1] == x and single[t] == y
        return t < len(single) and single[t] == u

    def _classify(self, node: Node) -> None:
        """Conflict classes (2 cardinal, 1 semi-cardinal, 0 non-cardinal) and the CG (or WDG) heuristic."""
        if not self.prioritize:
            node.classes = [0] * len(node.conflicts)
            if self.wdg is not None:
                node.h = self._wdg_h(node, node.classes)
            return
        classes = []
        mdds = node.mdds
        mdd = self._mdd
        for kind, a, b, t, u, v in node.conflicts:  # _cardinal_side for both agents, inlined (the hot loop)
            sa = mdds[a]
            if sa is None:
                sa = mdd(node, a)
            sb = mdds[b]
            if sb is None:
                sb = mdd(node, b)
            if kind == EDGE:
                cl = (t < len(sa) and sa[t - 1] == u and sa[t] == v) + (t < len(sb) and sb[t - 1] == v and sb[t] == u)
            else:
                cl = (kind == TARGET or (t < len(sa) and sa[t] == u)) + (t < len(sb) and sb[t] == u)
            classes.append(cl)
        node.classes = classes
        if self.wdg is not None:
            node.h = self._wdg_h(node, classes)
        elif self.heuristic:
            matched: set[int] = set()
            m = 0
            for c, cl in zip(node.conflicts, classes, strict=True):
                if cl == 2 and c[1] not in matched and c[2] not in matched:
                    matched.add(c[1])
                    matched.add(c[2])
                    m += 1
            node.h = m

    def _corridor_branches(self, node: Node, c: Conflict) -> list[tuple[int, str, int, int]] | None:
        from mrsched.planning.reasoning import corridor_branches

        return corridor_branches(self, node, c)

    def _rectangle_branches(self, node: Node, c: Conflict) -> list[tuple[int, str, Any, int]] | None:
        """Rectangle reasoning (:mod:`mrsched.planning.rectangle`): two barrier branches ``(agent, "V", vertex
        keys, 0)``, or ``None`` if ``c`` is not a rectangle conflict."""
        from mrsched.planning.rectangle import rectangle_branches

        return rectangle_branches(self, node, c)

    def _wdg_h(self, node: Node, classes: list[int]) -> int:
        from mrsched.planning.wdg import wdg_h

        assert self.wdg is not None
        return wdg_h(self.wdg, node, classes)

    def _choose(self, node: Node) -> Conflict:
        if node.classes is None:
            self._classify(node)
        assert node.classes is not None
        best = None
        best_key = None
        for c, cl in zip(node.conflicts, node.classes, strict=True):
            key = (-cl, c[3], c[0] != TARGET)
            if best_key is None or key < best_key:
                best, best_key = c, key
        assert best is not None
        return best

    # --- node order -----------------------------------------------------------------------------
    def _search(self, root: Node, t0: float) -> MAPFResult:
        self._classify(root)
        if root.h >= DEAD:
            return self._result(Status.INFEASIBLE, None, 0.0, t0, "two agents have no joint plan (WDG)")
        heap: list[tuple[int, int, int, Node]] = [(root.cost + root.h, len(root.conflicts), root.id, root)]
        # With WDG (an expensive h) a child's classes and h are computed when it is popped, not when it is
        # generated (as CBSH2-RTC does): it enters OPEN with the parent's f (pathmax), and goes back if its own
        # f is larger. Without WDG children are classified at once (the lifelong planners' order, unchanged).
        lazy = self.wdg is not None
        while heap:
            self._lb_on_stop = float(heap[0][0])
            f, _nc, _id, node = heappop(heap)
            if node.classes is None and node.conflicts:  # lazy: h not computed yet (node.h is the pathmax bound)
                bound = node.h
                self._classify(node)
                if node.h >= DEAD:
                    continue
                node.h = max(node.h, bound)
                if node.cost + node.h > f:
                    heappush(heap, (node.cost + node.h, len(node.conflicts), node.id, node))
                    continue
            if not node.conflicts:
                self.expanded += 1
                return self._result(Status.SOLVED, node.paths, float(node.cost), t0)
            self._check_limits()
            self.expanded += 1
            cat = self._cat(node.paths)
            for _ in range(64):  # bypass loop: adopt a child's path while it keeps the cost and helps
                c = self._choose(node)
                branches = ((self.corridor and self._corridor_branches(node, c))
                            or (self.rectangle and self._rectangle_branches(node, c)) or self._branches(c))
                children = [self._child(node, br, cat) for br in branches]
                assert node.classes is not None
                if not self.bypass or node.classes[node.conflicts.index(c)] == 2:
                    break
                adopted = False
                for ch in children:
                    if ch is not None and ch.cost == node.cost and len(ch.conflicts) < len(node.conflicts):
                        # the child's path also satisfies this node's constraints and has the same cost;
                        # the MDDs (which depend only on constraints and costs) stay valid
                        node.paths = ch.paths
                        cat = self._cat(node.paths)  # the table moves to the adopted path
                        node.lbs = ch.lbs
                        node.conflicts = ch.conflicts
                        node.classes = None
                        self.stats_bypass += 1
                        adopted = True
                        break
                if not adopted or not node.conflicts:
                    break
                self._check_limits()
            if not node.conflicts:
                heappush(heap, (node.cost + node.h, 0, node.id, node))
                continue
            for ch in children:
                if ch is None:
                    continue
                if lazy:
                    ch.h = max(0, node.cost + node.h - ch.cost)
                    heappush(heap, (ch.cost + ch.h, len(ch.conflicts), ch.id, ch))
                    continue
                self._classify(ch)
                if ch.h >= DEAD:
                    continue  # a pair of its agents has no joint plan: nothing below this child is solvable
                ch.h = max(ch.h, node.cost + node.h - ch.cost)  # pathmax keeps f monotone
                heappush(heap, (ch.cost + ch.h, len(ch.conflicts), ch.id, ch))
        return self._result(Status.INFEASIBLE, None, 0.0, t0, "every branch is infeasible")


def conflict_search(
    dom: Domain, starts: list[Cell], goals: list[Cell], *, w: float | None = None, **options: Any
) -> HighLevel:
    """The high-level search: CBS for ``w=None``, ECBS(w) for a float ``w >= 1``.

    An option that does not apply to the chosen search (e.g. ``bypass`` for ECBS) raises ``TypeError``.
    """
    if w is None:
        return CBS(dom, starts, goals, **options)
    from mrsched.planning.ecbs import ECBS

    return ECBS(dom, starts, goals, w=w, **options)


#: The name the shared high level had before CBS and ECBS were split (kept for callers).
ConflictSearch = conflict_search


def cbs(dom: Domain, starts: list[Cell], goals: list[Cell], **options: Any) -> MAPFResult:
    """Optimal sum-of-costs CBS with ICBS improvements, CG heuristic and target reasoning."""
    return CBS(dom, starts, goals, **options).solve()


def ecbs(dom: Domain, starts: list[Cell], goals: list[Cell], w: float = 1.5, **options: Any) -> MAPFResult:
    """ECBS(w): sum of costs ``<= w *`` optimal; ``lower_bound`` is min LB over OPEN at termination."""
    from mrsched.planning.ecbs import ECBS

    return ECBS(dom, starts, goals, w=w, **options).solve()


def precheck(dom: Domain, starts: list[Cell], goals: list[Cell]) -> str | None:
    """Cheap infeasibility reasons; see :meth:`Domain.precheck`."""
    return dom.precheck(starts, goals)
