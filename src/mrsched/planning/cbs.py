"""Conflict-based search: optimal CBS and bounded-suboptimal ECBS(w), sharing one high-level loop.

CBS: Sharon, Stern, Felner & Sturtevant 2015, "Conflict-based search for optimal multi-agent pathfinding",
with the ICBS improvements of Boyarski et al. 2015 (conflict prioritisation cardinal > semi-cardinal >
non-cardinal via MDDs, and bypassing), the CG heuristic of Felner et al. 2018 (here the size of a maximal
matching of the cardinal conflict graph, a lower bound on its minimum vertex cover, made consistent by
pathmax) and target reasoning of Li et al. 2021 (symmetry reasoning: a target conflict branches on the
finished agent's arrival time, the other branch bars the target cell for ever from that time).
ECBS: Barer, Sharon, Stern & Felner 2014: focal search at both levels; the high level's FOCAL holds the
nodes with ``cost <= w * LB`` where ``LB`` is the minimum lower bound over OPEN, ordered by number of
conflicts; the low level is focal A* returning its own true lower bound (min f over its OPEN).

What the high level needs from the domain: a :class:`~mrsched.planning.space.Domain`, per-agent
:class:`~mrsched.planning.space.AgentSpace` built from constraints, the low-level search, and the shared
conflict module. CBS and ECBS differ only in node ordering and which low-level search they call.
Sum-of-costs: an agent's cost is the time of its last arrival at its goal (path length - 1).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from heapq import heappop, heappush
from typing import Any

from mrsched.planning.conflicts import EDGE, TARGET, VERTEX, Conflict, all_conflicts, pair_conflicts
from mrsched.planning.lowlevel import ConflictTable, SearchResult, astar, focal_astar
from mrsched.planning.space import EMPTY, INF, AgentSpace, Constraints, Domain
from mrsched.types import Cell, Deadline, Status


@dataclass
class MAPFResult:
    """Outcome of a one-shot MAPF search, with statistics under stable names."""

    status: Status
    paths: list[list[Cell]] | None
    sum_of_costs: int = -1
    makespan: int = -1
    lower_bound: float = 0.0
    runtime_s: float = 0.0
    high_level_expanded: int = 0
    high_level_generated: int = 0
    low_level_expanded: int = 0
    reason: str = ""
    stats: dict[str, Any] = field(default_factory=dict)


def precheck(dom: Domain, starts: list[Cell], goals: list[Cell]) -> str | None:
    """Reasons an instance is infeasible that are cheap to see (shared cell, blocked or unreachable goal)."""
    if len(starts) != len(goals):
        return f"{len(starts)} starts but {len(goals)} goals"
    for what, cells in (("start", starts), ("goal", goals)):
        seen: dict[Cell, int] = {}
        for i, c in enumerate(cells):
            if not dom.is_free(c):
                return f"agent {i}: {what} {dom.grid.xy(c) if 0 <= c < dom.n else c} is not a free cell"
            if c in seen:
                return f"agents {seen[c]} and {i} share the {what} {dom.grid.xy(c)}"
            seen[c] = i
    for i, (s, g) in enumerate(zip(starts, goals, strict=True)):
        if dom.dist(g)[s] >= INF:
            return f"agent {i}: goal {dom.grid.xy(g)} is unreachable from {dom.grid.xy(s)}"
    return _path_component_order(dom, starts, goals)


def _path_component_order(dom: Domain, starts: list[Cell], goals: list[Cell]) -> str | None:
    """Agents in a component that is a simple path (a corridor) cannot pass each other: order must match."""
    nb = dom.neighbors
    comp_of: dict[Cell, int] = {}
    for s in starts:
        if s in comp_of:
            continue
        # collect the component; give up as soon as it is not a simple path
        cells = [s]
        comp_of[s] = s
        stack = [s]
        is_path = True
        while stack:
            c = stack.pop()
            if len(nb[c]) > 2:
                is_path = False
            for v in nb[c]:
                if v not in comp_of:
                    comp_of[v] = s
                    cells.append(v)
                    stack.append(v)
        if not is_path:
            continue
        ends = [c for c in cells if len(nb[c]) <= 1]
        if not ends:
            continue  # a cycle: agents can rotate, nothing to conclude cheaply
        order: dict[Cell, int] = {}
        prev, cur = -1, ends[0]
        while cur >= 0:
            order[cur] = len(order)
            nxt = [v for v in nb[cur] if v != prev]
            prev, cur = cur, (nxt[0] if nxt else -1)
        members = [i for i, c in enumerate(starts) if comp_of.get(c) == s]
        by_start = sorted(members, key=lambda i: order[starts[i]])
        by_goal = sorted(members, key=lambda i: order[goals[i]])
        if by_start != by_goal:
            return f"agents {by_start} are in a corridor and cannot pass each other to reach their goals"
    return None


def build_mdd(space: AgentSpace, cost: int) -> list[set[Cell]] | None:
    """Multi-valued decision diagram: per time step, the cells on some path of exactly ``cost`` steps."""
    dom = space.dom
    n = dom.n
    nb = dom.neighbors
    hd = space.h
    vc, ec, bf = space.cons.vertex, space.cons.edge, space.cons.block_from
    levels: list[set[Cell]] = [{space.start}]
    for t in range(1, cost + 1):
        nxt: set[Cell] = set()
        base = t * n
        rem = cost - t
        for c in levels[-1]:
            for v in nb[c] + (c,):
                if v in nxt or hd[v] > rem:
                    continue
                if vc and base + v in vc:
                    continue
                if bf and bf.get(v, INF) <= t:
                    continue
                if ec and (base + c) * n + v in ec:
                    continue
                nxt.add(v)
        levels.append(nxt)
    if space.goal not in levels[cost]:
        return None
    levels[cost] = {space.goal}
    for t in range(cost - 1, -1, -1):
        after = levels[t + 1]
        base = (t + 1) * n
        levels[t] = {
            c
            for c in levels[t]
            if any(v in after and not (ec and (base + c) * n + v in ec) for v in nb[c] + (c,))
        }
    return levels


class _Node:
    """A high-level node: one path and one constraint set per agent, plus its conflicts."""

    __slots__ = ("paths", "cons", "lbs", "conflicts", "cost", "lb", "h", "mdds", "id", "classes")

    def __init__(self) -> None:
        self.paths: list[list[Cell]] = []
        self.cons: list[Constraints] = []
        self.lbs: list[int] = []
        self.conflicts: list[Conflict] = []
        self.cost = 0
        self.lb = 0
        self.h = 0
        self.mdds: dict[int, list[set[Cell]] | None] = {}
        self.id = 0
        self.classes: list[int] | None = None


class ConflictSearch:
    """The shared high level; ``w=None`` is CBS (optimal), a float ``w >= 1`` is ECBS(w)."""

    def __init__(
        self,
        dom: Domain,
        starts: list[Cell],
        goals: list[Cell],
        *,
        w: float | None = None,
        deadline: Deadline | None = None,
        max_nodes: int = 200_000,
        max_expansions: int = 20_000_000,
        prioritize: bool = True,
        bypass: bool = True,
        heuristic: bool = True,
        target_reasoning: bool = True,
        max_memory_mb: float = 1536.0,
    ) -> None:
        self.dom = dom
        self.max_memory_mb = max_memory_mb
        self.starts = list(starts)
        self.goals = list(goals)
        self.k = len(starts)
        self.w = w
        self.deadline = deadline or Deadline()
        self.max_nodes = max_nodes
        self.max_expansions = max_expansions
        ecbs = w is not None
        self.prioritize = prioritize and not ecbs
        self.bypass = bypass and not ecbs
        self.heuristic = heuristic and not ecbs
        self.target_reasoning = target_reasoning
        self.ll_expanded = 0
        self.generated = 0
        self.expanded = 0
        self._ids = 0
        self.stats_bypass = 0

    # --- low level ------------------------------------------------------------------------------
    def _cat(self, paths: list[list[Cell]]) -> ConflictTable:
        """The conflict table of a node's paths, built once per expansion and shared by its children."""
        cat = ConflictTable(self.dom.n)
        for p in paths:
            if p:
                cat.add(p)
        return cat

    def _low(self, i: int, cons: Constraints, cat: ConflictTable) -> SearchResult:
        """Plan agent ``i`` under ``cons``; ``cat`` holds the other agents' paths (not agent ``i``'s)."""
        space = AgentSpace(self.dom, self.starts[i], self.goals[i], cons)
        budget = max(1, self.max_expansions - self.ll_expanded)
        if self.w is None:
            res = astar(space, cat, budget, self.deadline)
        else:
            res = focal_astar(space, self.w, cat, budget, self.deadline)
        self.ll_expanded += res.expanded
        return res

    def _mdd(self, node: _Node, i: int) -> list[set[Cell]] | None:
        if i not in node.mdds:
            space = AgentSpace(self.dom, self.starts[i], self.goals[i], node.cons[i])
            node.mdds[i] = build_mdd(space, len(node.paths[i]) - 1)
        return node.mdds[i]

    # --- conflicts ------------------------------------------------------------------------------
    def _agent_conflicts(self, i: int, paths: list[list[Cell]]) -> list[Conflict]:
        out: list[Conflict] = []
        pi = paths[i]
        for j, pj in enumerate(paths):
            if j != i:
                out.extend(pair_conflicts(i, pi, j, pj))
        return out

    def _cardinal_side(self, node: _Node, agent: int, c: Conflict) -> bool:
        kind, a, _b, t, u, v = c
        if kind == TARGET and agent == a:
            return True  # the finished agent must arrive later than t: its cost grows
        mdd = self._mdd(node, agent)
        if mdd is None:
            return False
        if kind == EDGE:
            x, y = (u, v) if agent == a else (v, u)
            return t < len(mdd) and mdd[t - 1] == {x} and mdd[t] == {y}
        return t < len(mdd) and mdd[t] == {u}

    def _classify(self, node: _Node) -> None:
        """Conflict classes (2 cardinal, 1 semi-cardinal, 0 non-cardinal) and the CG heuristic."""
        if not self.prioritize:
            node.classes = [0] * len(node.conflicts)
            return
        classes = []
        for c in node.conflicts:
            classes.append(int(self._cardinal_side(node, c[1], c)) + int(self._cardinal_side(node, c[2], c)))
        node.classes = classes
        if self.heuristic:
            matched: set[int] = set()
            m = 0
            for c, cl in zip(node.conflicts, classes, strict=True):
                if cl == 2 and c[1] not in matched and c[2] not in matched:
                    matched.add(c[1])
                    matched.add(c[2])
                    m += 1
            node.h = m

    def _choose(self, node: _Node) -> Conflict:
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

    def _branches(self, c: Conflict) -> list[tuple[int, str, int, int]]:
        """The two constraints a conflict splits on: (agent, kind, key, extra)."""
        kind, a, b, t, u, v = c
        n = self.dom.n
        if kind == VERTEX:
            return [(a, "v", t * n + u, 0), (b, "v", t * n + u, 0)]
        if kind == EDGE:
            return [(a, "e", (t * n + u) * n + v, 0), (b, "e", (t * n + v) * n + u, 0)]
        if self.target_reasoning:
            # either a's last arrival is after t, or a rests on u from t on and b must never be there again
            return [(a, "l", t + 1, 0), (b, "b", u, t)]
        return [(a, "v", t * n + u, 0), (b, "v", t * n + u, 0)]

    def _child(self, node: _Node, branch: tuple[int, str, int, int], cat: ConflictTable) -> _Node | None:
        i, kind, key, extra = branch
        cons = node.cons[i]
        if kind == "v":
            new = cons.with_vertex(key)
        elif kind == "e":
            new = cons.with_edge(key)
        elif kind == "l":
            new = cons.with_min_arrival(key)
        else:
            new = cons.with_block(key, extra)
        cat.add(node.paths[i], -1)
        try:
            res = self._low(i, new, cat)
        finally:
            cat.add(node.paths[i])
        if res.path is None:
            if res.status in (Status.TIMEOUT, Status.BUDGET):
                raise _Stop(res.status)
            return None
        child = _Node()
        child.paths = list(node.paths)
        child.paths[i] = res.path
        child.cons = list(node.cons)
        child.cons[i] = new
        # the child's constraints include the parent's, so the parent's bound for agent i still holds
        lb_i = max(res.lb, node.lbs[i])
        child.lbs = list(node.lbs)
        child.lbs[i] = lb_i
        child.cost = node.cost - (len(node.paths[i]) - 1) + res.cost
        child.lb = node.lb - node.lbs[i] + lb_i
        child.conflicts = [c for c in node.conflicts if c[1] != i and c[2] != i]
        child.conflicts.extend(self._agent_conflicts(i, child.paths))
        child.mdds = {a: m for a, m in node.mdds.items() if a != i}
        self._ids += 1
        child.id = self._ids
        self.generated += 1
        return child

    # --- main loop ------------------------------------------------------------------------------
    def solve(self) -> MAPFResult:
        t0 = time.perf_counter()
        reason = precheck(self.dom, self.starts, self.goals)
        if reason is not None:
            return self._result(Status.INFEASIBLE, None, 0.0, t0, reason)
        try:
            return self._solve(t0)
        except _Stop as stop:
            return self._result(stop.status, None, self._lb_on_stop, t0, "limit reached")

    def _root(self) -> _Node:
        root = _Node()
        root.paths = [[] for _ in range(self.k)]
        root.cons = [EMPTY] * self.k
        root.lbs = [0] * self.k
        # plan agents one by one, each avoiding the already-planned ones when it is free to (CAT)
        cat = ConflictTable(self.dom.n)
        for i in range(self.k):
            res = self._low(i, EMPTY, cat)
            if res.path is None:
                if res.status in (Status.TIMEOUT, Status.BUDGET):
                    raise _Stop(res.status)
                raise _Infeasible(f"agent {i} has no path")
            root.paths[i] = res.path
            root.lbs[i] = res.lb
            cat.add(res.path)
        root.cost = sum(len(p) - 1 for p in root.paths)
        root.lb = sum(root.lbs)
        found = all_conflicts(root.paths, self.dom.n)
        pairs = sorted({(min(c[1], c[2]), max(c[1], c[2])) for c in found})
        for a, b in pairs:
            root.conflicts.extend(pair_conflicts(a, root.paths[a], b, root.paths[b]))
        self.generated = 1
        return root

    def _solve(self, t0: float) -> MAPFResult:
        self._lb_on_stop = 0.0
        try:
            root = self._root()
        except _Infeasible as e:
            return self._result(Status.INFEASIBLE, None, 0.0, t0, str(e))
        if self.w is None:
            return self._cbs(root, t0)
        return self._ecbs(root, t0)

    def _check_limits(self) -> None:
        if self.deadline.expired():
            raise _Stop(Status.TIMEOUT)
        if self.generated >= self.max_nodes or self.ll_expanded >= self.max_expansions:
            raise _Stop(Status.BUDGET)
        if not self.expanded & 63 and _rss_mb() > self.max_memory_mb:
            raise _Stop(Status.BUDGET)

    def _cbs(self, root: _Node, t0: float) -> MAPFResult:
        self._classify(root)
        heap: list[tuple[int, int, int, _Node]] = [(root.cost + root.h, len(root.conflicts), root.id, root)]
        while heap:
            self._lb_on_stop = float(heap[0][0])
            f, _nc, _id, node = heappop(heap)
            if not node.conflicts:
                self.expanded += 1
                return self._result(Status.SOLVED, node.paths, float(node.cost), t0)
            self._check_limits()
            self.expanded += 1
            cat = self._cat(node.paths)
            for _ in range(64):  # bypass loop: adopt a child's path while it keeps the cost and helps
                c = self._choose(node)
                branches = self._branches(c)
                children = [self._child(node, br, cat) for br in branches]
                assert node.classes is not None
                if not self.bypass or node.classes[node.conflicts.index(c)] == 2:
                    break
                adopted = False
                for br, ch in zip(branches, children, strict=True):
                    if ch is not None and ch.cost == node.cost and len(ch.conflicts) < len(node.conflicts):
                        # the child's path also satisfies this node's constraints and has the same cost;
                        # the MDDs (which depend only on constraints and costs) stay valid
                        cat.add(node.paths[br[0]], -1)
                        cat.add(ch.paths[br[0]])
                        node.paths = ch.paths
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
                self._classify(ch)
                ch.h = max(ch.h, node.cost + node.h - ch.cost)  # pathmax keeps f monotone
                heappush(heap, (ch.cost + ch.h, len(ch.conflicts), ch.id, ch))
        return self._result(Status.INFEASIBLE, None, 0.0, t0, "every branch is infeasible")

    def _ecbs(self, root: _Node, t0: float) -> MAPFResult:
        w = self.w
        assert w is not None
        open_heap: list[tuple[int, int]] = [(root.lb, root.id)]
        nodes: dict[int, _Node] = {root.id: root}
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

    def _result(
        self, status: Status, paths: list[list[Cell]] | None, lb: float, t0: float, reason: str = ""
    ) -> MAPFResult:
        soc = sum(len(p) - 1 for p in paths) if paths is not None else -1
        mk = max((len(p) - 1 for p in paths), default=0) if paths is not None else -1
        return MAPFResult(
            status=status,
            paths=[list(p) for p in paths] if paths is not None else None,
            sum_of_costs=soc,
            makespan=mk,
            lower_bound=lb,
            runtime_s=time.perf_counter() - t0,
            high_level_expanded=self.expanded,
            high_level_generated=self.generated,
            low_level_expanded=self.ll_expanded,
            reason=reason,
            stats={"bypasses": self.stats_bypass},
        )


def _rss_mb() -> float:
    """Resident memory of this process in MiB (0 where /proc is unavailable)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * _PAGE / 1048576
    except (OSError, ValueError, IndexError):
        return 0.0


_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


class _Stop(Exception):
    def __init__(self, status: Status) -> None:
        super().__init__(status.value)
        self.status = status


class _Infeasible(Exception):
    pass


def cbs(dom: Domain, starts: list[Cell], goals: list[Cell], **options: Any) -> MAPFResult:
    """Optimal sum-of-costs CBS with ICBS improvements, CG heuristic and target reasoning."""
    return ConflictSearch(dom, starts, goals, w=None, **options).solve()


def ecbs(dom: Domain, starts: list[Cell], goals: list[Cell], w: float = 1.5, **options: Any) -> MAPFResult:
    """ECBS(w): sum of costs ``<= w *`` optimal; ``lower_bound`` is min LB over OPEN at termination."""
    if w < 1.0:
        raise ValueError(f"suboptimality bound w must be >= 1, got {w}")
    return ConflictSearch(dom, starts, goals, w=w, **options).solve()
