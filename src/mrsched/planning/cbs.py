"""Optimal conflict-based search (CBS) with the ICBS improvements, and ``conflict_search``, the one entry point.

CBS: Sharon, Stern, Felner & Sturtevant 2015, "Conflict-based search for optimal multi-agent pathfinding",
with the ICBS improvements of Boyarski et al. 2015 (conflict prioritisation cardinal > semi-cardinal >
non-cardinal via MDDs, and bypassing), the CG heuristic of Felner et al. 2018 (here the size of a maximal
matching of the cardinal conflict graph, a lower bound on its minimum vertex cover, made consistent by
pathmax) and target reasoning of Li et al. 2021 (symmetry reasoning: a target conflict branches on the
finished agent's arrival time, the other branch bars the target cell for ever from that time); as options,
CBSH2-RTC's target-first conflict order and target claims, and disjoint splitting (Li et al. 2019).
The parts shared with ECBS (nodes, splitting, limits) are in :mod:`mrsched.planning.highlevel`; ECBS is in
:mod:`mrsched.planning.ecbs`.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
from heapq import heappop, heappush
from typing import Any

from mrsched.planning.conflicts import EDGE, TARGET, Conflict
from mrsched.planning.highlevel import HighLevel, MAPFResult, Node, SearchOptions
from mrsched.planning.lowlevel import ConflictTable, SearchResult, astar
from mrsched.planning.space import INF, AgentSpace, Constraints, Domain
from mrsched.registry import option
from mrsched.types import Cell, Deadline, Status

#: A node's ``h`` when WDG finds a pair of its agents with no joint plan (see :data:`mrsched.planning.wdg.DEAD`).
DEAD = INF


@dataclass(frozen=True)
class CBSOptions(SearchOptions):
    """CBS's options: the limits, the ICBS improvements (on) and the CBSH2-RTC techniques (off unless asked for).

    ``plan_default``: the techniques ``mrsched plan`` switches on when not told otherwise (docs/planning-eecbs.md).
    """

    prioritize: bool = option(True, "conflict prioritisation: cardinal > semi-cardinal > non-cardinal (ICBS)",
                              technique=True, plain=False)
    bypass: bool = option(True, "bypassing: adopt a child's path that keeps the cost and has fewer conflicts (ICBS)",
                          technique=True, plain=False)
    heuristic: bool = option(True, "the CG heuristic: a matching of the cardinal conflict graph", technique=True,
                             plain=False)
    wdg: bool = option(False, "the WDG heuristic: pairs' extra cost from two-agent searches", technique=True)
    wdg_nodes: int = option(100, "high-level node budget of each WDG pair search", ge=1)
    corridor: bool = option(False, "corridor reasoning (Li et al. 2020)", technique=True, plan_default=True)
    rectangle: bool = option(False, "rectangle reasoning (Li et al. 2019)", technique=True, plan_default=True)
    disjoint: bool = option(False, "disjoint splitting (Li et al. 2019)", technique=True, plan_default=True)
    target_first: bool = option(False, "target conflicts split first (CBSH2-RTC)", technique=True,
                                plan_default=True)
    target_claim: bool = option(False, "target reasoning with claims (CBSH2-RTC)", technique=True,
                                plan_default=True)


class CBS(HighLevel):
    """Optimal CBS; ``prioritize``, ``bypass``, ``heuristic``, ``target_reasoning`` and ``wdg`` switch the
    improvements (``wdg``, the WDG heuristic of :mod:`mrsched.planning.wdg`, ``corridor``, corridor reasoning
    of :mod:`mrsched.planning.reasoning`, ``rectangle``, rectangle reasoning of :mod:`mrsched.planning.rectangle`,
    ``target_first`` (target conflicts split first), ``target_claim`` (target reasoning with claims) and
    ``disjoint`` (disjoint splitting) are off unless asked for)."""

    Options = CBSOptions

    def __init__(self, dom: Domain, starts: list[Cell], goals: list[Cell], options: CBSOptions | None = None, *,
                 deadline: Deadline | None = None, **changes: Any) -> None:
        super().__init__(dom, starts, goals, options, deadline=deadline, **changes)
        opts = self.options
        assert isinstance(opts, CBSOptions)
        self.prioritize = opts.prioritize
        self.bypass = opts.bypass
        self.heuristic = opts.heuristic
        self.corridor = opts.corridor
        self.rectangle = opts.rectangle
        self.disjoint = opts.disjoint
        self.target_first = opts.target_first
        self.target_claim = opts.target_claim
        self._by_dist: dict[int, tuple[list[int], list[Cell]]] = {}  # disjoint splitting: cells by distance
        self.memo_infeasible = bool(opts.wdg or opts.corridor or opts.rectangle or opts.disjoint)
        self.wdg = None
        if opts.wdg:
            from mrsched.planning.wdg import PairWeights

            self.wdg = PairWeights(self, opts.wdg_nodes)

    def _plan(self, space: AgentSpace, cat: ConflictTable, budget: int) -> SearchResult:
        return astar(space, cat, budget, self.deadline)

    def native_refusal(self) -> str | None:
        """``None`` if the native high level runs this search: CBS itself (not a subclass, such as WDG's pair
        searches, which the native high level runs inside its own WDG), else why not."""
        if type(self) is not CBS:
            return f"{type(self).__name__} has no native high level"
        return None

    def _native_settings(self) -> dict[str, Any]:
        opts = self.options
        assert isinstance(opts, CBSOptions)
        return {"ecbs": False, "w": 1.0, "prioritize": self.prioritize, "bypass": self.bypass,
                "heuristic": self.heuristic, "disjoint": self.disjoint, "target_first": self.target_first,
                "target_claim": self.target_claim, "corridor": self.corridor, "rectangle": self.rectangle,
                "width": self.dom.width, "wdg": self.wdg is not None, "wdg_nodes": opts.wdg_nodes}

    # --- conflict classes -----------------------------------------------------------------------
    def _cardinal_side(self, node: Node, agent: int, c: Conflict) -> bool:
        """Whether every optimal path of ``agent`` under its constraints meets conflict ``c``."""
        return self._mdd_cardinal(node, agent, c)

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

    def _split(self, node: Node, c: Conflict, cat: ConflictTable) -> list[Node | None]:
        """The children of ``node`` for conflict ``c``: one if a positive constraint or a claim settles it, else
        corridor or rectangle reasoning's two, else target claims', disjoint splitting's or the plain split's."""
        if node.pos is not None or node.claims is not None:
            settled = self._settled(node, c)
            if settled is not None:
                return [] if settled[0] < 0 else [self._child(node, settled, cat)]
        branches = ((self.corridor and self._corridor_branches(node, c))
                    or (self.rectangle and self._rectangle_branches(node, c)))
        if branches:
            return [self._child(node, br, cat) for br in branches]
        if c[0] == TARGET and self.target_claim and self.target_reasoning:
            return self._target_children(node, c, cat)
        if self.disjoint and c[0] != TARGET:
            return self._disjoint_children(node, c, cat)
        return [self._child(node, br, cat) for br in self._branches(c)]

    def _settled(self, node: Node, c: Conflict) -> tuple[int, str, Any, int] | None:
        """The one branch of conflict ``c`` that the node's positive constraints or claims leave (``(-1, ...)``:
        none, the node has no solution), or ``None`` if they say nothing about ``c``."""
        kind, a, b, t, u, _v = c
        if kind == TARGET:
            claims = node.claims
            tc = claims.get(u, INF) if claims is not None else INF
            return (b, "b", u, tc) if tc <= t else None
        pos = node.pos
        if pos is None:
            return None
        fa = all(x in pos[a] for x in self._must(c, True))
        fb = all(x in pos[b] for x in self._must(c, False))
        if not (fa or fb):
            return None
        if fa and fb:
            return (-1, "", 0, 0)
        br = self._branches(c)
        return br[1] if fa else br[0]

    def _target_children(self, node: Node, c: Conflict, cat: ConflictTable) -> list[Node | None]:
        """Target reasoning with claims (as CBSH2-RTC's length constraints): agent ``a`` rests at its goal ``u``
        since ``t`` or earlier and ``b`` is there at ``t``. Either ``a`` arrives after ``t``, or ``a`` is done by
        ``t`` and then no other agent may be at ``u`` from ``t`` on: the second child claims ``u`` from ``t``, so a
        later target conflict there with any agent has one child (:meth:`_settled`: that agent keeps off ``u`` from
        ``t``)."""
        t, u = c[3], c[4]
        claims = node.claims
        first, second = (self._child(node, br, cat) for br in self._branches(c))
        if second is not None:
            second.claims = {**claims, u: t} if claims is not None else {u: t}
        return [first, second]

    # --- disjoint splitting ---------------------------------------------------------------------
    @staticmethod
    def _must(c: Conflict, a_side: bool) -> tuple[tuple[int, Cell], ...]:
        """The positive constraints ``(t, cell)`` that put one side of vertex or edge conflict ``c`` where it is (an
        edge: its two ends)."""
        kind, _a, _b, t, u, v = c
        if kind != EDGE:
            return ((t, u),)
        return ((t - 1, u), (t, v)) if a_side else ((t - 1, v), (t, u))

    def _disjoint_children(self, node: Node, c: Conflict, cat: ConflictTable) -> list[Node | None]:
        """Disjoint splitting (Li, Harabor, Stuckey, Ma & Koenig, ICAPS 2019) of a vertex or edge conflict:
        agent ``p`` keeps out of the conflict, or ``p`` must be there and the other agent keeps out. The two
        children share no solution, so no plan is searched twice. A positive constraint is held as the negative
        constraints it implies on ``p`` (every other cell ``p`` could reach by then, at that time), so the low
        level, MDDs and reasoning need nothing new; ``node.pos`` keeps it to settle later conflicts at once
        (:meth:`_settled`)."""
        br = self._branches(c)
        p = c[1]  # the positive goes to the first agent (either is sound; choosing by cardinality measured no better)
        first = self._child(node, br[0], cat)
        second = self._child(node, br[1], cat)
        if second is not None:
            must = self._must(c, True)
            cons = second.cons[p]
            keys = frozenset().union(*(self._positive_keys(p, t, u) for t, u in must))
            second.cons[p] = Constraints(cons.vertex | keys, cons.edge, cons.block_from, cons.min_arrival)
            pos = list(node.pos) if node.pos is not None else [frozenset()] * self.k
            pos[p] = pos[p].union(must)
            second.pos = pos
            second.mdds[p] = None  # p's MDD narrows to the paths through the positive constraint
        return [first, second]

    def _positive_keys(self, i: int, t: int, u: Cell) -> frozenset[int]:
        """The vertex keys of every cell except ``u`` that agent ``i`` could be at at time ``t`` ("``i`` is at ``u``
        at ``t``" as negative constraints)."""
        by = self._by_dist.get(i)
        if by is None:
            d = self.dom.dist(self.starts[i])
            cells = sorted((c for c in range(self.dom.n) if d[c] < INF), key=d.__getitem__)
            by = self._by_dist[i] = ([d[c] for c in cells], cells)
        dists, cells = by
        base = t * self.dom.n
        return frozenset(base + c for c in cells[:bisect_right(dists, t)] if c != u)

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
        pos, claims = node.pos, node.claims
        first = self.target_first
        for c, cl in zip(node.conflicts, node.classes, strict=True):
            kind = c[0]
            if kind == TARGET:
                if claims is not None and claims.get(c[4], INF) <= c[3]:
                    return c  # a claim settles it: one child, no branching
            elif pos is not None and self._settled(node, c) is not None:
                return c  # a positive constraint settles it: one child (or none)
            key = (-cl, kind != TARGET, c[3]) if first else (-cl, c[3], kind != TARGET)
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
                children = self._split(node, c, cat)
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
