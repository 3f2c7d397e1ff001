"""The distance cache against a plain BFS, its bound, and the rotation PIBT on small cases."""

from __future__ import annotations

from collections import deque

import numpy as np

from mrsched.lorr.distances import UNREACHABLE, DistanceCache
from mrsched.lorr.grid import Grid
from mrsched.lorr.pibt import RotationPIBT
from mrsched.lorr.rules import CLOCKWISE, FORWARD, WAIT, advance, first_violation

ROWS = ["......", ".@@.@.", "...@..", "@.....", "...@@@"]


def grid(rows=ROWS) -> Grid:
    return Grid.from_passable(len(rows), len(rows[0]), np.array([ch != "@" for ch in "".join(rows)]))


def bfs(g: Grid, goal: int) -> list[int]:
    dist = [UNREACHABLE] * g.n_nodes
    dist[goal] = 0
    todo = deque([goal])
    while todo:
        v = todo.popleft()
        for w in g.nbr[v].tolist():
            if w < g.n_nodes and dist[w] == UNREACHABLE:
                dist[w] = dist[v] + 1
                todo.append(w)
    return dist


def test_cache_tables_match_bfs_and_stay_bounded() -> None:
    g = grid(ROWS + ["@@@@@@", "@....@"])  # the last row's cells cannot reach the rest
    cache = DistanceCache(g, capacity=3)
    for goal in [0, 5, 9, 0, 14, 20, g.n_nodes - 1, 5]:
        assert cache.table(goal)[:-1].tolist() == bfs(g, goal)
        assert cache.table(goal)[-1] == UNREACHABLE  # the sentinel
        assert cache.tables.shape[0] <= 3 and len(cache.slot_of) <= 3
    assert cache.computed > 3  # evicted tables were computed again


def test_one_robot_turns_then_goes() -> None:
    g = grid()
    cache = DistanceCache(g, 8)
    pibt = RotationPIBT(g, cache, 1)
    nodes, heads = g.nodes([0]).astype(np.int64), np.zeros(1, dtype=np.int8)  # (0, 0) facing east
    goal = g.nodes([12])  # (2, 0): south twice
    seen = []
    for _ in range(3):
        act = pibt.plan(nodes, heads, goal.astype(np.int64))
        seen.append(int(act[0]))
        nodes, heads = advance(g.nbr, nodes, heads, act)
    assert seen == [CLOCKWISE, FORWARD, FORWARD] and g.cell_of[nodes[0]] == 12
    assert int(pibt.plan(nodes, heads, goal.astype(np.int64))[0]) == WAIT  # at the goal it stays


def test_many_robots_never_break_a_rule() -> None:
    g = grid()
    rng = np.random.default_rng(0)
    cache = DistanceCache(g, 64)
    nodes = rng.choice(g.n_nodes, size=10, replace=False).astype(np.int64)
    heads = rng.integers(0, 4, size=10).astype(np.int8)
    pibt = RotationPIBT(g, cache, 10, seed=2)
    reached = 0
    goals = rng.integers(0, g.n_nodes, size=10).astype(np.int64)
    for _ in range(200):
        act = pibt.plan(nodes, heads, goals)
        nxt, heads = advance(g.nbr, nodes, heads, act)
        assert first_violation(nodes, nxt, g.n_nodes) is None
        nodes = nxt
        done = nodes == goals
        reached += int(done.sum())
        goals[done] = rng.integers(0, g.n_nodes, size=int(done.sum()))
    assert reached >= 30
