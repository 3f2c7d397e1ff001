"""The WDG heuristic for CBS (Li, Felner, Boyarski, Koenig & Ma, IJCAI 2019, "Improved heuristics for multi-agent
path finding with conflict-based search").

A node's *weighted pairwise dependency graph* has an edge between two agents whose paths conflict, weighted by how
much more the pair must pay together than alone: ``w(a, b) = opt2(a, b) - cost(a) - cost(b)``, where ``opt2`` is
the optimal sum of costs of the two agents alone under the node's constraints (a small CBS, :class:`PairCBS`).
Any solution below the node pays at least an edge-weighted minimum vertex cover of that graph (values ``x_a >= 0``
with ``x_a + x_b >= w(a, b)`` on every edge), so its value is an admissible ``h``. The pair searches are cached by
the two agents' constraint sets, which children share with their parents, so a child recomputes only the pairs
of the agent it re-planned. Only pairs with a cardinal conflict are searched (weight >= 1); the other conflicting
pairs count 0, a lower bound, so ``h`` stays admissible (on warehouse maps searching every pair cost more time
than the nodes it saved). A pair search that hits its node budget yields its lower bound instead (still
admissible); a pair with no joint solution makes the node a dead end.
"""

from __future__ import annotations

import math
from typing import Any

from mrsched.planning import engine
from mrsched.planning.cbs import CBS
from mrsched.planning.highlevel import Node
from mrsched.planning.space import INF, AgentSpace, Constraints, Domain
from mrsched.types import Cell, Status

#: The weight of a pair that has no joint solution under its constraints: the node is a dead end.
DEAD = INF
#: Connected components up to this many agents get the exact vertex cover; larger ones a matching bound.
EXACT_MAX = 10


def merge(a: Constraints, b: Constraints) -> Constraints:
    """The constraints of both sets (a pair search adds its own to the node's)."""
    if not (b.vertex or b.edge or b.block_from or b.min_arrival):
        return a
    bf = dict(a.block_from)
    for c, t in b.block_from.items():
        bf[c] = min(t, bf.get(c, INF))
    return Constraints(a.vertex | b.vertex, a.edge | b.edge, bf, max(a.min_arrival, b.min_arrival))


class PairWeights:
    """The WDG edge weights of one CBS search, cached by (agents, constraint sets)."""

    def __init__(self, owner: CBS, max_nodes: int, cardinal_only: bool = True) -> None:
        self.owner = owner
        self.max_nodes = max_nodes
        self.cardinal_only = cardinal_only
        # (a, b, id(cons_a), id(cons_b)) -> (cons_a, cons_b, weight); holding the sets keeps their ids unique
        self._cache: dict[tuple[int, int, int, int], tuple[Constraints, Constraints, int]] = {}
        self.searches = 0

    def weight(self, node: Node, a: int, b: int, cardinal: bool) -> int:
        """``w(a, b)`` for a pair with a conflict; only a pair with a cardinal conflict is searched (others: 0)."""
        if not cardinal and self.cardinal_only:
            return 0
        ca, cb = node.cons[a], node.cons[b]
        key = (a, b, id(ca), id(cb))
        hit = self._cache.get(key)
        if hit is not None:
            return hit[2]
        w = self._pair(node, a, b)
        if cardinal and w < 1:
            w = 1  # a cardinal conflict alone costs at least one more step
        self._cache[key] = (ca, cb, w)
        return w

    def _pair(self, node: Node, a: int, b: int) -> int:
        own = self.owner
        self.searches += 1
        sub = PairCBS(
            own.dom, [own.starts[a], own.starts[b]], [own.goals[a], own.goals[b]], [node.cons[a], node.cons[b]],
            deadline=own.deadline,
            max_nodes=self.max_nodes, max_expansions=max(1, own.max_expansions - own.ll_expanded),
            target_reasoning=own.target_reasoning, max_memory_mb=own.max_memory_mb,
            corridor=own.corridor, rectangle=own.rectangle,  # the owner's symmetry reasoning, as in CBSH2-RTC
        )
        res = sub.solve()
        own.ll_expanded += res.low_level_expanded
        alone = len(node.paths[a]) + len(node.paths[b]) - 2
        if res.status is Status.SOLVED:
            return max(0, res.sum_of_costs - alone)
        if res.status is Status.INFEASIBLE:
            return DEAD
        return max(0, math.ceil(res.lower_bound - 1e-9) - alone)


class PairCBS(CBS):
    """CBS on two agents whose constraints start from ``base`` (a node's sets), with the CG heuristic, no WDG, and
    the owner's corridor and rectangle reasoning."""

    subsearch = True  # no precheck (the pair passed the full instance's), low-level memos on

    def __init__(self, dom: Domain, starts: list[Cell], goals: list[Cell], base: list[Constraints],
                 **options: Any) -> None:
        super().__init__(dom, starts, goals, **options)
        self.base = base

    def _space(self, i: int, cons: Constraints) -> AgentSpace:
        return AgentSpace(self.dom, self.starts[i], self.goals[i], merge(self.base[i], cons))


def min_vertex_cover(edges: dict[tuple[int, int], int], backend: str | engine.Backend | None = None) -> int:
    """The edge-weighted minimum vertex cover: min ``sum x`` with ``x_a + x_b >= w`` on every edge, ``x >= 0``.

    Exact on connected components of up to :data:`EXACT_MAX` agents (branch and bound); a larger component
    gets a greedy weighted matching, a lower bound on its cover (the bound stays admissible). The native engine
    computes the same value in C++.
    """
    nat = engine.get(backend).native
    if nat is not None:
        return nat.min_vertex_cover(edges, EXACT_MAX)
    adj: dict[int, dict[int, int]] = {}
    for (a, b), w in edges.items():
        if w <= 0:
            continue
        adj.setdefault(a, {})[b] = max(w, adj.get(a, {}).get(b, 0))
        adj.setdefault(b, {})[a] = max(w, adj.get(b, {}).get(a, 0))
    seen: set[int] = set()
    total = 0
    for s in sorted(adj):
        if s in seen:
            continue
        comp = []
        stack = [s]
        seen.add(s)
        while stack:
            v = stack.pop()
            comp.append(v)
            for u in adj[v]:
                if u not in seen:
                    seen.add(u)
                    stack.append(u)
        total += _exact(comp, adj) if len(comp) <= EXACT_MAX else _matching(comp, adj)
    return total


def _matching(comp: list[int], adj: dict[int, dict[int, int]]) -> int:
    used: set[int] = set()
    out = 0
    pairs = sorted(((w, a, b) for a in comp for b, w in adj[a].items() if a < b), reverse=True)
    for w, a, b in pairs:
        if a not in used and b not in used:
            used.add(a)
            used.add(b)
            out += w
    return out


def _exact(comp: list[int], adj: dict[int, dict[int, int]]) -> int:
    order = sorted(comp, key=lambda v: (-len(adj[v]), v))
    hi = {v: max(adj[v].values()) for v in order}
    x: dict[int, int] = {}
    # an upper bound to start from: everyone at its largest incident weight
    best = [sum(hi.values())]

    def rec(i: int, cost: int) -> None:
        if cost >= best[0]:
            return
        if i == len(order):
            best[0] = cost
            return
        v = order[i]
        lo = 0
        for u, w in adj[v].items():
            xu = x.get(u)
            if xu is not None and w - xu > lo:
                lo = w - xu
        for val in range(lo, hi[v] + 1):
            x[v] = val
            rec(i + 1, cost + val)
        del x[v]

    rec(0, 0)
    return best[0]


def wdg_h(weights: PairWeights, node: Node, classes: list[int]) -> int:
    """The WDG value of ``node`` (``DEAD`` if some conflicting pair has no joint solution)."""
    card: dict[tuple[int, int], bool] = {}
    for c, cl in zip(node.conflicts, classes, strict=True):
        a, b = (c[1], c[2]) if c[1] < c[2] else (c[2], c[1])
        card[(a, b)] = card.get((a, b), False) or cl == 2
    edges: dict[tuple[int, int], int] = {}
    for (a, b), is_card in card.items():
        w = weights.weight(node, a, b, is_card)
        if w >= DEAD:
            return DEAD
        edges[(a, b)] = w
    return min_vertex_cover(edges, weights.owner.dom.backend)
