"""The part of conflict-based search that CBS and ECBS share: nodes, splitting, children, limits, results.

A high-level node holds one path and one constraint set per agent plus the conflicts between the paths. A child
shares with its parent every path, constraint set and MDD it did not change (only the re-planned agent's are new),
and an MDD is kept as its singleton levels only (4 bytes a level), so a node costs a few KB, not its paths' MDDs.
:class:`HighLevel` builds the root, splits a conflict into two constrained children (re-planning one agent
each with the low-level search) and enforces the limits, each with its own status: ``node_budget``
(``max_nodes`` generated nodes), ``expansion_budget`` (``max_expansions`` low-level expansions), ``memory``
(the process's resident memory above ``max_memory_mb``) and ``timeout``. The node order — what makes a search
CBS (:mod:`mrsched.planning.cbs`) or ECBS (:mod:`mrsched.planning.ecbs`) — is each subclass's ``_search``.
Grid questions (cell-time keys, MDD layers) are asked of the :class:`~mrsched.planning.space.Domain` and the
per-agent :class:`~mrsched.planning.space.AgentSpace`.
Sum-of-costs: an agent's cost is the time of its last arrival at its goal (path length - 1).
"""

from __future__ import annotations

import os
import time
from array import array
from dataclasses import dataclass, field
from typing import Any

from mrsched.planning import engine
from mrsched.planning.conflicts import EDGE, TARGET, VERTEX, Conflict, agent_conflicts, all_conflicts, pair_conflicts
from mrsched.planning.lowlevel import ConflictTable, SearchResult, conflict_table
from mrsched.planning.space import EMPTY, INF, AgentSpace, Constraints, Domain
from mrsched.registry import Options, configure, option
from mrsched.types import Cell, Deadline, Status


@dataclass(frozen=True)
class SearchOptions(Options):
    """The limits and switches every conflict-based search takes (CBS's and ECBS's own extend them)."""

    max_nodes: int = option(200_000, "high-level nodes generated before the search stops (node_budget)", ge=1)
    max_expansions: int = option(20_000_000, "low-level expansions before the search stops (expansion_budget)",
                                 ge=1)
    target_reasoning: bool = option(True, "target reasoning (Li et al. 2021): a target conflict branches on the "
                                    "finished agent's arrival", technique=True, plain=False)
    max_memory_mb: float = option(1536.0, "resident memory above which the search stops (memory)", gt=0)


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


class Node:
    """A high-level node: one path and one constraint set per agent, plus its conflicts."""

    __slots__ = ("paths", "cons", "lbs", "conflicts", "cost", "lb", "h", "mdds", "id", "classes", "pos", "claims")

    def __init__(self) -> None:
        self.paths: list[list[Cell]] = []
        self.cons: list[Constraints] = []
        self.lbs: list[int] = []
        self.conflicts: list[Conflict] = []
        self.cost = 0
        self.lb = 0
        self.h = 0
        #: per agent, the singleton levels of its MDD (``space.AgentSpace.mdd_singles``), ``None`` until needed
        self.mdds: list[array | None] = []
        self.id = 0
        self.classes: list[int] | None = None
        #: per agent, its positive constraints ``(t, cell)`` (disjoint splitting); ``None`` while there are none
        self.pos: list[frozenset[tuple[int, Cell]]] | None = None
        #: target claims: goal cell -> the time from which only its own agent may be there (``None``: none)
        self.claims: dict[Cell, int] | None = None


class HighLevel:
    """The shared high level; subclasses give the node order (``_search``) and the low-level call (``_plan``)."""

    #: A search run inside another one on some of its agents (WDG's pair searches): it skips the precheck (its
    #: agents' starts and goals passed the full instance's) and memoises repeated low-level results (``_low``,
    #: ``_low_first``).
    subsearch = False
    #: Run :meth:`Domain.precheck` first (``False`` also marks a sub-search, as ``subsearch`` does).
    precheck = True

    #: The options class of this search (a subclass's extends :class:`SearchOptions`).
    Options: type[SearchOptions] = SearchOptions

    def __init__(self, dom: Domain, starts: list[Cell], goals: list[Cell], options: SearchOptions | None = None, *,
                 deadline: Deadline | None = None, **changes: Any) -> None:
        """``options`` (default: the class's ``Options()``), with ``changes`` by name, e.g. ``CBS(dom, s, g,
        corridor=True)``; ``deadline`` is the wall-clock limit (none by default)."""
        self.options = opts = configure(self.Options, options, changes)
        self.dom = dom
        self.max_memory_mb = opts.max_memory_mb
        self.starts = list(starts)
        self.goals = list(goals)
        self.k = len(starts)
        self.deadline = deadline or Deadline()
        self.max_nodes = opts.max_nodes
        self.max_expansions = opts.max_expansions
        self.target_reasoning = opts.target_reasoning
        self.ll_expanded = 0
        self.generated = 0
        self.expanded = 0
        self._ids = 0
        self.stats_bypass = 0
        self._lb_on_stop = 0.0
        #: remember infeasible (start, goal, constraints) on the domain (see ``_low``); CBS sets it when one of the
        #: one-shot techniques is on, so the lifelong planners' budgets are spent as before
        self.memo_infeasible = False
        self._cat_table: ConflictTable | None = None  # the one conflict table, moved from node to node by diffs
        self._cat_paths: list[list[Cell]] = []  # the paths it holds now
        self._levels: dict[tuple[int, int, int], tuple[Constraints, list[set[Cell]] | None]] = {}
        #: the reasoning modules' memos of this search, by name (each bounded by its module)
        self.memos: dict[str, dict] = {}

    def _sub(self) -> bool:
        return self.subsearch or not self.precheck

    def memo_sizes(self) -> dict[str, int]:
        """Entries in each memo this search uses (its own and its domain's), for tests and diagnostics."""
        out = {name: len(m) for name, m in self.memos.items()}
        out["mdd_levels"] = len(self._levels)
        out["domain_infeasible"] = len(self.dom.infeasible_memo)
        out["domain_first_plans"] = len(self.dom.plan_memo)
        return out

    # --- low level ------------------------------------------------------------------------------
    def _plan(self, space: AgentSpace, cat: ConflictTable, budget: int) -> SearchResult:
        raise NotImplementedError

    def _search(self, root: Node, t0: float) -> MAPFResult:
        raise NotImplementedError

    def _cat(self, paths: list[list[Cell]]) -> ConflictTable:
        """The conflict table of a node's paths, shared by its children: one table per search, brought from the
        last node's paths to these by removing and adding only the paths that differ (nodes share path objects
        with their ancestors, so consecutive nodes differ in a few agents)."""
        cat = self._cat_table
        if cat is None:
            cat = self._cat_table = conflict_table(self.dom.n, self.dom.backend)
            self._cat_paths = list(paths)
            for p in paths:
                if p:
                    cat.add(p)
            return cat
        held = self._cat_paths
        for i, p in enumerate(paths):
            q = held[i]
            if q is not p:
                if q:
                    cat.add(q, -1)
                if p:
                    cat.add(p)
                held[i] = p
        return cat

    def _space(self, i: int, cons: Constraints) -> AgentSpace:
        return AgentSpace(self.dom, self.starts[i], self.goals[i], cons)

    def _low(self, i: int, cons: Constraints, cat: ConflictTable) -> SearchResult:
        """Plan agent ``i`` under ``cons``; ``cat`` holds the other agents' paths (not agent ``i``'s).

        A sub-search (``subsearch``: WDG's pair searches), and a search with ``memo_infeasible`` set, remembers
        on the domain which (start, goal, constraints) have no path: infeasibility is proved by exhausting the
        space, so it does not depend on the conflict table, and pair searches meet the same infeasible child again
        and again (random-32-32-20, 50 agents: 1133 of 1136 infeasible pair searches were repeats, three quarters
        of the low-level time).
        """
        space = self._space(i, cons)
        key = None
        if self.memo_infeasible or self._sub():
            c = space.cons
            key = (space.start, space.goal, c.vertex, c.edge, frozenset(c.block_from.items()), c.min_arrival)
            if key in self.dom.infeasible_memo:
                return SearchResult(Status.INFEASIBLE, None, -1, INF, 0)
        res = self._plan(space, cat, max(1, self.max_expansions - self.ll_expanded))
        self.ll_expanded += res.expanded
        if key is not None and res.status is Status.INFEASIBLE:
            memo = self.dom.infeasible_memo
            if len(memo) >= 65536:
                memo.clear()
            memo.add(key)
        return res

    def _low_first(self, cons: Constraints, cat: ConflictTable) -> SearchResult:
        """``_low`` for agent 0 of a sub-search's root, memoised on the domain: with an empty conflict table its plan
        depends only on its start, goal and constraint set, and WDG's pair searches re-plan the same agent under
        the same set (an unchanged node's) again and again. Only budget-independent results are kept."""
        space = self._space(0, cons)
        memo = self.dom.plan_memo
        key = (type(self).__name__, space.start, space.goal, id(space.cons))
        hit = memo.get(key)
        if hit is not None and hit[0] is space.cons:
            return hit[1]
        res = self._plan(space, cat, max(1, self.max_expansions - self.ll_expanded))
        self.ll_expanded += res.expanded
        if not res.status.limited:
            if len(memo) >= 4096:
                memo.clear()
            memo[key] = (space.cons, res)  # holding the set keeps its id unique
        return res

    def _mdd_cardinal(self, node: Node, agent: int, c: Conflict) -> bool:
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

    def _mdd(self, node: Node, i: int) -> array:
        """Agent ``i``'s MDD at its path's cost, as singleton levels (empty if none), computed once per node."""
        m = node.mdds[i]
        if m is None:
            m = node.mdds[i] = self._space(i, node.cons[i]).mdd_singles(len(node.paths[i]) - 1)
        return m

    def _mdd_levels(self, node: Node, i: int) -> list[set[Cell]] | None:
        """Agent ``i``'s full MDD at its path's cost (every level's cells), for symmetry reasoning; cached by
        (agent, constraint set, cost) for a while, not kept in the nodes."""
        cons = node.cons[i]
        cost = len(node.paths[i]) - 1
        key = (i, id(cons), cost)
        hit = self._levels.get(key)
        if hit is not None and hit[0] is cons:
            return hit[1]
        if len(self._levels) >= MDD_LEVELS_CAP:
            self._levels.clear()
        levels = self._space(i, cons).mdd(cost)
        self._levels[key] = (cons, levels)
        return levels

    # --- conflicts and splitting ----------------------------------------------------------------
    def _agent_conflicts(self, i: int, paths: list[list[Cell]]) -> list[Conflict]:
        return agent_conflicts(i, paths, self.dom.backend)

    def _branches(self, c: Conflict) -> list[tuple[int, str, Any, int]]:
        """The two constraints a conflict splits on: (agent, kind, key, extra)."""
        kind, a, b, t, u, v = c
        dom = self.dom
        if kind == VERTEX:
            return [(a, "v", dom.vertex_key(t, u), 0), (b, "v", dom.vertex_key(t, u), 0)]
        if kind == EDGE:
            return [(a, "e", dom.edge_key(t, u, v), 0), (b, "e", dom.edge_key(t, v, u), 0)]
        if self.target_reasoning:
            # either a's last arrival is after t, or a rests on u from t on and b must never be there again
            return [(a, "l", t + 1, 0), (b, "b", u, t)]
        return [(a, "v", dom.vertex_key(t, u), 0), (b, "v", dom.vertex_key(t, u), 0)]

    def _child(self, node: Node, branch: tuple[int, str, Any, int], cat: ConflictTable) -> Node | None:
        i, kind, key, extra = branch
        cons = node.cons[i]
        if kind == "v":
            new = cons.with_vertex(key)
        elif kind == "e":
            new = cons.with_edge(key)
        elif kind == "l":
            new = cons.with_min_arrival(key)
        elif kind == "V":  # a set of vertex constraints (``key``: space-time vertex keys; rectangle barriers)
            new = Constraints(cons.vertex | key, cons.edge, cons.block_from, cons.min_arrival)
        elif kind == "r":  # a range constraint (corridor reasoning): not at cell ``key`` at any time in [0, extra]
            dom = self.dom
            new = Constraints(cons.vertex | {dom.vertex_key(t, key) for t in range(extra + 1)}, cons.edge,
                              cons.block_from, cons.min_arrival)
        else:
            new = cons.with_block(key, extra)
        cat.add(node.paths[i], -1)
        try:
            res = self._low(i, new, cat)
        finally:
            cat.add(node.paths[i])
        if res.path is None:
            if res.status.limited:
                raise _Stop(res.status)
            return None
        child = Node()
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
        child.mdds = list(node.mdds)
        child.mdds[i] = None
        child.pos = node.pos
        child.claims = node.claims
        self._ids += 1
        child.id = self._ids
        self.generated += 1
        return child

    # --- the native high level ----------------------------------------------------------------------
    def native_refusal(self) -> str | None:
        """Why this search does not run on the native high level (``None``: it does, on a native-engine domain
        with :func:`engine.high_level` ``"native"``). CBS and ECBS say which of their options are not native yet."""
        return f"{type(self).__name__} has no native high level"

    def _native_settings(self) -> dict[str, Any]:
        raise NotImplementedError

    def _solve_native(self, nat: Any, t0: float) -> MAPFResult:
        """The same search on the native high level (native/highlevel.cpp): same paths, costs and counts."""
        (st, paths, lb, self.expanded, self.generated, self.ll_expanded, self.stats_bypass, reason,
         node_bytes) = nat.high_level(
            self.dom, self.starts, self.goals,
            {**self._native_settings(), "max_nodes": self.max_nodes, "max_expansions": self.max_expansions,
             "max_memory_mb": float(self.max_memory_mb), "target_reasoning": self.target_reasoning,
             "memo_infeasible": self.memo_infeasible, "deadline_s": _seconds(self.deadline),
             "mdd_levels_cap": MDD_LEVELS_CAP})
        res = self._result(HL_STATUS[st], paths, float(lb), t0, reason)
        res.stats["high_level"] = "native"
        res.stats["bytes_per_node"] = round(node_bytes / max(1, self.generated))
        return res

    # --- main loop ------------------------------------------------------------------------------
    def solve(self) -> MAPFResult:
        t0 = time.perf_counter()
        reason = None if self._sub() else self.dom.precheck(self.starts, self.goals)
        if reason is not None:
            return self._result(Status.INFEASIBLE, None, 0.0, t0, reason)
        nat = self.dom.backend.native
        if nat is not None and not self._sub() and engine.high_level() == "native" and self.native_refusal() is None:
            return self._solve_native(nat, t0)
        try:
            try:
                root = self._root()
            except _Infeasible as e:
                return self._result(Status.INFEASIBLE, None, 0.0, t0, str(e))
            return self._search(root, t0)
        except _Stop as stop:
            return self._result(stop.status, None, self._lb_on_stop, t0, f"limit reached ({stop.status.value})")

    def root(self) -> Node:
        """The root node (every agent planned alone against the ones before it, its conflicts found), as the
        search starts from; for tests and tools that look at a node's conflicts."""
        return self._root()

    def _root(self) -> Node:
        root = Node()
        root.paths = [[] for _ in range(self.k)]
        root.cons = [EMPTY] * self.k
        root.lbs = [0] * self.k
        root.mdds = [None] * self.k
        # plan agents one by one, each avoiding the already-planned ones when it is free to (CAT)
        cat = conflict_table(self.dom.n, self.dom.backend)
        for i in range(self.k):
            res = self._low_first(EMPTY, cat) if i == 0 and self._sub() else self._low(i, EMPTY, cat)
            if res.path is None:
                if res.status.limited:
                    raise _Stop(res.status)
                raise _Infeasible(f"agent {i} has no path")
            root.paths[i] = res.path
            root.lbs[i] = res.lb
            cat.add(res.path)
        root.cost = sum(len(p) - 1 for p in root.paths)
        root.lb = sum(root.lbs)
        found = all_conflicts(root.paths, self.dom.n, self.dom.backend)
        pairs = sorted({(min(c[1], c[2]), max(c[1], c[2])) for c in found})
        for a, b in pairs:
            root.conflicts.extend(pair_conflicts(a, root.paths[a], b, root.paths[b], backend=self.dom.backend))
        self.generated = 1
        return root

    def _check_limits(self) -> None:
        if self.deadline.expired():
            raise _Stop(Status.TIMEOUT)
        if self.generated >= self.max_nodes:
            raise _Stop(Status.NODE_BUDGET)
        if self.ll_expanded >= self.max_expansions:
            raise _Stop(Status.EXPANSION_BUDGET)
        if not self.expanded & 63 and _rss_mb() > self.max_memory_mb:
            raise _Stop(Status.MEMORY)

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
            stats={"bypasses": self.stats_bypass, "high_level": "python"},
        )


#: full MDDs (every level's cells) a search keeps cached for symmetry reasoning (``HighLevel._mdd_levels``, and
#: the native high level's twin of it); the cache is emptied when it is full. A module constant so a test can
#: make the native cache empty itself while a rectangle check still reads an MDD it returned.
MDD_LEVELS_CAP = 512

#: the native high level's status codes by number (native/highlevel.cpp, HLStatus)
HL_STATUS = (Status.SOLVED, Status.INFEASIBLE, Status.EXPANSION_BUDGET, Status.TIMEOUT, Status.NODE_BUDGET,
             Status.MEMORY)


def _seconds(deadline: Deadline) -> float:
    """A deadline as the native calls take it: the seconds left, or -1 for none."""
    return -1.0 if deadline.seconds is None else deadline.remaining()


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
