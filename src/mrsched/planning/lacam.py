"""LaCAM: lazy constraints addition search for MAPF (Okumura, AAAI 2023), docs/design.md §3.

A depth-first search over joint configurations. Each high-level node is a configuration; its successors are
generated lazily by PIBT (:mod:`mrsched.planning.pibt`) under a growing set of low-level constraints ("agent i
goes to cell v next"), added one agent at a time in the node's priority order, so every successor
configuration is eventually tried: the search is complete (it reports infeasible only after exhausting every
reachable configuration) and suboptimal. The node budget and the deadline bound it deterministically.

This is the reference; the native backend runs a port of it (src/mrsched/planning/native/pibt.cpp) with
identical plans and counters.
"""

from __future__ import annotations

import time
from collections import deque

from mrsched.planning import engine
from mrsched.planning.cbs import MAPFResult
from mrsched.planning.pibt import PIBTCore, _finish, _tiebreak, goal_distances, native_result
from mrsched.types import Cell, Deadline, Status
from mrsched.world.grid import Grid


class _Constraint:
    """A low-level node: agent ``who`` goes to ``where`` next, on top of its parent's constraints."""

    __slots__ = ("parent", "who", "where", "depth")

    def __init__(self, parent: _Constraint | None, who: int, where: Cell) -> None:
        self.parent, self.who, self.where = parent, who, where
        self.depth = 0 if parent is None else parent.depth + 1

    def fixed(self) -> dict[int, Cell]:
        out: dict[int, Cell] = {}
        c: _Constraint | None = self
        while c is not None and c.parent is not None:
            out[c.who] = c.where
            c = c.parent
        return dict(reversed(list(out.items())))


class _Node:
    """A high-level node: a configuration, its parent, its agents' priorities and its pending constraints."""

    __slots__ = ("config", "parent", "order", "priority", "tree")

    def __init__(self, config: tuple[Cell, ...], parent: _Node | None, priority: list[float]) -> None:
        self.config, self.parent, self.priority = config, parent, priority
        self.order = sorted(range(len(config)), key=lambda a: -priority[a])
        self.tree: deque[_Constraint] = deque([_Constraint(None, -1, -1)])


def lacam_solve(grid: Grid, starts: list[Cell], goals: list[Cell], *, deadline: Deadline | None = None,
                max_nodes: int = 1_000_000, backend: str | engine.Backend | None = None) -> MAPFResult:
    """Solve a one-shot MAPF instance with LaCAM; paths are validated by the caller (:func:`solve`).

    ``backend``: the planning engine (``None``: the process default)."""
    t0 = time.perf_counter()
    nat = engine.get(backend).native
    if nat is not None:
        return native_result(grid, starts, goals, nat.lacam_solve(grid, starts, goals, max_nodes, deadline), t0)
    n = len(starts)
    dist, refused = goal_distances(grid, starts, goals, t0)
    if refused is not None:
        return refused
    if len(set(starts)) != n or len(set(goals)) != n:
        return MAPFResult(Status.INFEASIBLE, None, reason="two agents share a start or a goal cell",
                          runtime_s=time.perf_counter() - t0)
    lb = float(sum(dist[a][starts[a]] for a in range(n)))
    core = PIBTCore(grid)
    goal_cfg = tuple(goals)
    tie = [_tiebreak(a) for a in range(n)]
    root = _Node(tuple(starts), None, [dist[a][starts[a]] / max(1, grid.size) + tie[a] * 1e-3 for a in range(n)])
    explored: dict[tuple[Cell, ...], _Node] = {root.config: root}
    open_: list[_Node] = [root]
    generated = 1
    expanded = 0
    while open_:
        if deadline is not None and deadline.expired():
            return _fail(Status.TIMEOUT, lb, t0, expanded, generated, core, "deadline reached")
        if generated >= max_nodes:
            return _fail(Status("node_budget"), lb, t0, expanded, generated, core, f"{max_nodes} high-level nodes")
        node = open_[-1]
        if node.config == goal_cfg:
            configs = []
            x: _Node | None = node
            while x is not None:
                configs.append(x.config)
                x = x.parent
            configs.reverse()
            paths = [[cfg[a] for cfg in configs] for a in range(n)]
            res = _finish(grid, starts, goals, paths, lb, t0, expanded, core.expanded)
            res.high_level_generated = generated
            return res
        if not node.tree:
            open_.pop()
            continue
        expanded += 1
        low = node.tree.popleft()
        if low.depth < n:  # lazily add the next agent's possible moves as constraints
            i = node.order[low.depth]
            here = node.config[i]
            for v in (here, *grid.neighbors[here]):
                node.tree.append(_Constraint(low, i, v))
        nxt = core.step(list(node.config), dist, node.order, low.fixed() if low.depth else None, goals)
        if nxt is None:
            continue
        cfg = tuple(nxt)
        seen = explored.get(cfg)
        if seen is not None:
            open_.append(seen)  # LaCAM*'s re-insertion: resume from the known configuration
            continue
        pr = [0.0 if cfg[a] == goals[a] else node.priority[a] + 1.0 for a in range(n)]
        pr = [p if p > 0 else tie[a] * 1e-3 for a, p in enumerate(pr)]
        child = _Node(cfg, node, pr)
        explored[cfg] = child
        open_.append(child)
        generated += 1
    return _fail(Status.INFEASIBLE, lb, t0, expanded, generated, core, "every reachable configuration explored")


def _fail(status: Status, lb: float, t0: float, expanded: int, generated: int, core: PIBTCore,
          reason: str) -> MAPFResult:
    return MAPFResult(status, None, lower_bound=lb, runtime_s=time.perf_counter() - t0,
                      high_level_expanded=expanded, high_level_generated=generated,
                      low_level_expanded=core.expanded, reason=reason)
