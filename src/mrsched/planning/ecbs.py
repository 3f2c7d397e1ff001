"""ECBS(w), bounded-suboptimal conflict-based search (Barer, Sharon, Stern & Felner 2014).

Focal search at both levels: the high level's FOCAL holds the nodes with ``cost <= w * LB``, where ``LB`` is
the minimum lower bound over OPEN, ordered by number of conflicts; the low level is focal A* returning its
own true lower bound (min f over its OPEN). The parts shared with CBS are in :mod:`mrsched.planning.highlevel`.

What EECBS (Li, Ruml & Koenig, AAAI 2021) adds, each an option and off by default (so the lifelong planners and
their results are unchanged): ``prioritize`` picks cardinal conflicts first, judged on the MDDs of the agents
whose path is provably optimal under their constraints (cost = lower bound); ``bypass`` adopts a child's path into
the node instead of branching when the child keeps ``cost <= w * LB`` and has fewer conflicts (Boyarski et al.
2015, as adapted by EECBS); ``ees`` replaces FOCAL by explicit estimation search (Thayer & Ruml 2011): OPEN
ordered by an online-learnt estimate of the solution cost below a node, FOCAL = the nodes within ``w`` of the
best estimate ordered by conflicts, CLEANUP ordered by lower bound, and a node is taken from the first of the
three whose choice keeps ``cost <= w * LB``. Every node keeps ``cost <= w * lb(node)``, so the plan returned
always costs at most ``w`` times the optimum. The CG/WDG heuristics are CBS's: passing them is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
from heapq import heappop, heappush
from typing import Any

from mrsched.planning.conflicts import TARGET, Conflict
from mrsched.planning.highlevel import HighLevel, MAPFResult, Node, SearchOptions
from mrsched.planning.lowlevel import ConflictTable, SearchResult, focal_astar
from mrsched.planning.space import AgentSpace, Domain
from mrsched.registry import option
from mrsched.types import Cell, Deadline, Status


@dataclass(frozen=True)
class ECBSOptions(SearchOptions):
    """ECBS's options: the bound ``w``, the limits and the EECBS techniques (off by default)."""

    w: float = option(1.5, "suboptimality bound: the plan costs at most w times the optimum", ge=1)
    prioritize: bool = option(False, "cardinal conflicts first, judged on provably optimal paths (EECBS)",
                              technique=True)
    bypass: bool = option(False, "bypassing within the bound (EECBS)", technique=True)
    ees: bool = option(False, "explicit estimation search in place of FOCAL (EECBS)", technique=True)


class ECBS(HighLevel):
    """ECBS(w): the sum of costs of the plan found is at most ``w`` times the optimum."""

    Options = ECBSOptions

    def __init__(self, dom: Domain, starts: list[Cell], goals: list[Cell], options: ECBSOptions | None = None, *,
                 deadline: Deadline | None = None, **changes: Any) -> None:
        super().__init__(dom, starts, goals, options, deadline=deadline, **changes)
        opts = self.options
        assert isinstance(opts, ECBSOptions)
        self.w = float(opts.w)
        self.prioritize = opts.prioritize
        self.bypass = opts.bypass
        self.ees = opts.ees

    def _plan(self, space: AgentSpace, cat: ConflictTable, budget: int) -> SearchResult:
        return focal_astar(space, self.w, cat, budget, self.deadline)

    def native_refusal(self) -> str | None:
        """``None`` if the native high level runs this search: ECBS itself, with or without explicit estimation
        search (a subclass only if it says so, as windowed ECBS does), else why not."""
        if type(self) is not ECBS:
            return f"{type(self).__name__} has no native high level"
        return None

    def _native_settings(self) -> dict[str, Any]:
        return {"ecbs": True, "w": self.w, "ees": self.ees, "prioritize": self.prioritize, "bypass": self.bypass,
                "heuristic": False,
                "disjoint": False, "target_first": False, "target_claim": False, "corridor": False, "rectangle": False,
                "width": self.dom.width}

    # --- conflict choice and bypass ------------------------------------------------------------------
    def _cardinal_side(self, node: Node, agent: int, c: Conflict) -> bool:
        """Whether re-planning ``agent`` around ``c`` must raise its cost: only known for an optimal path."""
        if len(node.paths[agent]) - 1 != node.lbs[agent]:
            return False
        return self._mdd_cardinal(node, agent, c)

    def _choose(self, node: Node) -> tuple[Conflict, int]:
        """The conflict to split on and its class (2 cardinal, 1 semi-cardinal, 0 non-cardinal or not judged)."""
        if not self.prioritize:
            return min(node.conflicts, key=lambda x: (x[3], x[0] != TARGET)), 0
        best, best_key = None, None
        for c in node.conflicts:
            cl = int(self._cardinal_side(node, c[1], c)) + int(self._cardinal_side(node, c[2], c))
            key = (-cl, c[3], c[0] != TARGET)
            if best_key is None or key < best_key:
                best, best_key = c, key
        assert best is not None and best_key is not None
        return best, -best_key[0]

    def _expand(self, node: Node, bound: float) -> tuple[list[Node], bool]:
        """The children of ``node``; with ``bypass``, first adopt children's paths while that is allowed.

        Returns ``(children, bypassed)``; if ``bypassed`` the node itself changed (and may have no conflicts
        left, in which case it goes back to OPEN instead of being split). A child is adopted when its cost stays
        ``<= bound`` (``w * LB``) and it has fewer conflicts; the node keeps its constraints and lower bounds
        (the child's path also satisfies them), so ``cost <= w * lb(node)`` still holds.
        """
        cat = self._cat(node.paths)
        bypassed = False
        for _ in range(64):
            c, cl = self._choose(node)
            branches = self._branches(c)
            children = [ch for br in branches if (ch := self._child(node, br, cat)) is not None]
            if not self.bypass or cl == 2:
                return children, bypassed
            best = None
            for ch in children:
                if ch.cost <= bound and len(ch.conflicts) < len(node.conflicts):
                    if best is None or (len(ch.conflicts), ch.cost) < (len(best.conflicts), best.cost):
                        best = ch
            if best is None:
                return children, bypassed
            i = next(a for a in range(self.k) if best.paths[a] is not node.paths[a])
            node.paths = best.paths
            cat = self._cat(node.paths)  # the table moves to the adopted path
            node.cost = best.cost
            node.conflicts = best.conflicts
            node.mdds = list(node.mdds)  # the node's own list (its children share the old one)
            node.mdds[i] = None
            self.stats_bypass += 1
            if not bypassed:
                self._ids += 1
                node.id = self._ids  # a changed node: entries left in the queues under the old id are stale
            bypassed = True
            if not node.conflicts:
                return [], True
            self._check_limits()
        return children, bypassed

    def _search(self, root: Node, t0: float) -> MAPFResult:
        if self.ees:
            return self._search_ees(root, t0)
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
            children, bypassed = self._expand(node, w * lb_min)
            if bypassed and not node.conflicts:
                children = [node]  # conflict-free now: back to OPEN and FOCAL, to be returned when chosen
            for ch in children:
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

    # --- explicit estimation search ---------------------------------------------------------------
    def _search_ees(self, root: Node, t0: float) -> MAPFResult:
        """EES over the high-level nodes (EECBS): CLEANUP by ``lb``, OPEN by ``f^``, FOCAL by conflicts.

        ``f^ = cost + h^`` with ``h^ = d^ * e_h`` and ``d^ = d / (1 - e_d)``, ``d`` the node's conflicts; the
        one-step errors ``e_h`` (cost added by the best child) and ``e_d`` (conflicts it left beyond one fewer)
        are averaged online over the expansions (Thayer, Dionne & Ruml 2011). The estimate steers which node is
        taken, never the bound: a node is taken only if its cost is ``<= w * LB``, or it is CLEANUP's head.
        """
        w = self.w
        alive: dict[int, Node] = {root.id: root}
        cleanup: list[tuple[int, int]] = [(root.lb, root.id)]
        open_heap: list[tuple[float, int]] = [(float(root.cost), root.id)]
        focal: list[tuple[int, float, int]] = []  # (conflicts, f^, id) of nodes with f^ <= w * min f^
        pending: list[tuple[float, int]] = [(float(root.cost), root.id)]  # alive nodes not (or no longer) in FOCAL
        err_h = err_d = 0.0
        n_err = 0

        def head(heap: list) -> tuple:
            while heap[0][-1] not in alive:
                heappop(heap)
            return heap[0]

        while alive:
            lb_min = head(cleanup)[0]
            self._lb_on_stop = float(lb_min)
            bound_f = w * head(open_heap)[0] + 1e-9
            while pending and pending[0][0] <= bound_f:
                fv, nid = heappop(pending)
                if nid in alive:
                    heappush(focal, (len(alive[nid].conflicts), fv, nid))
            while focal and (focal[0][2] not in alive or focal[0][1] > bound_f):
                _d, fv, nid = heappop(focal)
                if nid in alive:  # the best estimate fell: this node waits until it is within w again
                    heappush(pending, (fv, nid))
            bound = w * lb_min
            node = None
            if focal and alive[focal[0][2]].cost <= bound:
                node = alive[focal[0][2]]
            elif alive[head(open_heap)[1]].cost <= bound:
                node = alive[head(open_heap)[1]]
            else:
                node = alive[head(cleanup)[1]]
            del alive[node.id]
            if not node.conflicts:
                self.expanded += 1
                return self._result(Status.SOLVED, node.paths, float(lb_min), t0)
            self._check_limits()
            self.expanded += 1
            parent_cost, parent_d = node.cost, len(node.conflicts)
            children, bypassed = self._expand(node, bound)
            if bypassed and not node.conflicts:
                children = [node]
            elif children:
                best = min(children, key=lambda ch: (ch.cost, len(ch.conflicts)))
                n_err += 1
                err_h += (max(0, best.cost - parent_cost) - err_h) / n_err
                err_d += (max(0, len(best.conflicts) - parent_d + 1) - err_d) / n_err
            e_d = min(err_d, 0.99)
            for ch in children:
                d = len(ch.conflicts)
                fv = ch.cost + (d / (1.0 - e_d)) * err_h
                alive[ch.id] = ch
                heappush(cleanup, (ch.lb, ch.id))
                heappush(open_heap, (fv, ch.id))
                heappush(pending, (fv, ch.id))
        return self._result(Status.INFEASIBLE, None, 0.0, t0, "every branch is infeasible")
