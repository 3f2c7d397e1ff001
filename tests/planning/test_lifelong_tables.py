"""Distance tables carried from one lifelong call's domain to the next (planners._DomainCache, native/lifelong.cpp)
are the tables the new domain's own search makes, value for value; and the lean lifelong bookkeeping (the kept
paths' reservation table, prioritized planning's derived times) agrees with the path-by-path definitions."""

from __future__ import annotations

import os
import random

import numpy as np
import pytest

from mrsched.planning import engine
from mrsched.planning.conflicts import pair_conflicts
from mrsched.planning.planners import _DomainCache, _Kept, prioritized_fallback
from mrsched.planning.space import AgentSpace, Constraints, Domain
from mrsched.world.grid import Grid

COMPARES_ENGINES = True  # the first test is about the native engine, against the pure-Python search

pytestmark = pytest.mark.skipif(os.environ.get(engine.ENV) == "1", reason=f"{engine.ENV}=1: one engine only")


def random_grid(rng: random.Random, h: int, w: int, walls: float) -> Grid:
    return Grid(np.array([[rng.random() >= walls for _ in range(w)] for _ in range(h)]))


def test_adopted_tables_equal_a_fresh_search_on_random_obstacle_changes() -> None:
    if not engine.available():
        pytest.fail(f"the native planning engine is not usable ({engine.why_not()})")
    engine.use("native")
    try:
        adopted, left = _adoptions(random.Random(3))
    finally:
        engine.reset()
    assert adopted > 100 and left > 10  # both ways ran: repaired tables and tables left to the search


def _adoptions(rng: random.Random) -> tuple[int, int]:
    adopted = left = 0
    for trial in range(60):
        grid = random_grid(rng, rng.randint(4, 14), rng.randint(4, 14), rng.choice([0.0, 0.15, 0.3]))
        free = [c for c in range(grid.size) if grid.free[c]]
        if len(free) < 6:
            continue
        cache = _DomainCache()
        obstacles = frozenset(rng.sample(free, rng.randint(0, len(free) // 4)))
        for _step in range(8):
            open_cells = [c for c in free if c not in obstacles]
            goals = rng.sample(open_cells, min(len(open_cells), rng.randint(1, 8)))
            dom = cache.get(grid, obstacles, goals)
            assert dom.backend.native is not None
            ref = Domain(grid, obstacles, backend="python")
            for g in goals:
                assert dom.backend.native.dist(dom, g) == ref.dist(g), (trial, g)
                c = rng.choice(free)
                assert dom.distance(c, g) == ref.dist(g)[c]
            # the next call: a few robots stop (added), a few start moving (removed), sometimes many
            k = rng.choice([1, 1, 2, 3, len(free) // 3])
            change = set(rng.sample(free, min(k, len(free))))
            obstacles = frozenset(obstacles ^ change)
        adopted += cache.adopted
        left += cache.left
    return adopted, left


def test_kept_table_finds_exactly_the_pairwise_conflicts() -> None:
    rng = random.Random(5)
    seen = 0
    for _ in range(3000):
        n = rng.randint(2, 9)

        def walk(n: int = n) -> list[int]:
            c = rng.randrange(n)
            p = [c]
            for _ in range(rng.choice([0, 1, rng.randint(1, 12)])):
                c = min(n - 1, max(0, c + rng.choice([-1, 0, 1])))
                p.append(c)
            return p

        kept: list[list[int]] = []
        table = _Kept(n)
        for _ in range(rng.randint(1, 4)):  # mutually conflict-free, as _valid_current keeps them
            q = walk()
            if not any(pair_conflicts(0, q, 1, o, first=True) for o in kept):
                kept.append(q)
                table.add(q)
        p = walk()
        expect = any(pair_conflicts(0, p, 1, q, first=True) for q in kept)
        assert table.conflicts(p) == expect, (p, kept)
        seen += expect
    assert seen > 300


def test_prioritized_fallback_times_equal_the_agent_space_derivation() -> None:
    """The fallback's kept-up-to-date goal_min_t and t_static are what AgentSpace derives from the sets."""
    rng = random.Random(9)
    grid = Grid(np.ones((6, 7), dtype=bool))
    checked = 0
    orig = Constraints.assume_times

    def check(self, n, goal, gmin, ts):  # type: ignore[no-untyped-def]
        nonlocal checked
        fresh = AgentSpace(dom, 0, goal, Constraints(self.vertex, self.edge, dict(self.block_from)))
        assert (fresh.goal_min_t, fresh.t_static) == (gmin, ts)
        checked += 1
        return orig(self, n, goal, gmin, ts)

    Constraints.assume_times = check  # type: ignore[method-assign]
    try:
        for _ in range(40):
            dom = Domain(grid)
            cells = rng.sample(range(grid.size), 16)
            starts = {r: cells[r] for r in range(8)}
            goals = {r: cells[8 + r] for r in range(8)}
            prioritized_fallback(dom, starts, goals, {})
    finally:
        Constraints.assume_times = orig  # type: ignore[method-assign]
    assert checked > 100
