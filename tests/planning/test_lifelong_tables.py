"""Distance tables carried from one lifelong call's domain to the next (planners._DomainCache, native/lifelong.cpp)
are the tables the new domain's own search makes, value for value; the lean lifelong bookkeeping (the kept
paths' reservation table, prioritized planning's derived times) agrees with the path-by-path definitions; and the
native twins of prioritized planning's passes and of the kept-path loop (lifelong.cpp) return what the Python
loops return."""

from __future__ import annotations

import os
import random
from types import SimpleNamespace

import numpy as np
import pytest

from mrsched.planning import engine
from mrsched.planning.conflicts import pair_conflicts
from mrsched.planning.planners import ConflictBasedPlanner, _DomainCache, _Kept, prioritized_fallback
from mrsched.planning.space import AgentSpace, Constraints, Domain
from mrsched.world.grid import Grid

COMPARES_ENGINES = True  # the first test is about the native engine, against the pure-Python search

pytestmark = pytest.mark.skipif(os.environ.get(engine.ENV) == "1", reason=f"{engine.ENV}=1: one engine only")


def random_grid(rng: random.Random, h: int, w: int, walls: float) -> Grid:
    return Grid(np.array([[rng.random() >= walls for _ in range(w)] for _ in range(h)]))


def random_free_grid(rng: random.Random, lo: int, hi: int, walls: list[float]) -> tuple[Grid, list[int]]:
    """A random grid of ``lo``-``hi`` rows and columns and its free cells."""
    grid = random_grid(rng, rng.randint(lo, hi), rng.randint(lo, hi), rng.choice(walls))
    return grid, [c for c in range(grid.size) if grid.free[c]]


def _native_needed() -> None:
    if not engine.available():
        pytest.fail(f"the native planning engine is not usable ({engine.why_not()})")


def test_adopted_tables_equal_a_fresh_search_on_random_obstacle_changes() -> None:
    _native_needed()
    engine.use("native")
    try:
        adopted, left = _adoptions(random.Random(3))
    finally:
        engine.reset()
    assert adopted > 100 and left > 10  # both ways ran: repaired tables and tables left to the search


def _adoptions(rng: random.Random) -> tuple[int, int]:
    adopted = left = 0
    for trial in range(60):
        grid, free = random_free_grid(rng, 4, 14, [0.0, 0.15, 0.3])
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
            dom = Domain(grid, backend="python")  # the Python loop derives the times (the native one: C++)
            cells = rng.sample(range(grid.size), 16)
            starts = {r: cells[r] for r in range(8)}
            goals = {r: cells[8 + r] for r in range(8)}
            prioritized_fallback(dom, starts, goals, {})
    finally:
        Constraints.assume_times = orig  # type: ignore[method-assign]
    assert checked > 100


def _walk(rng: random.Random, dom: Domain, start: int, steps: int) -> list[int]:
    """A random path of ``steps`` moves (waits included) over the domain's free cells."""
    p = [start]
    for _ in range(steps):
        p.append(rng.choice(dom.moves[p[-1]]))
    return p


def test_native_prioritized_passes_equal_the_python_loop() -> None:
    """Same paths, same robots left waiting, same expansion and search counts, with and without kept paths and
    protection of the waiting robots, on random grids crowded enough that robots are left waiting."""
    _native_needed()
    rng = random.Random(11)
    waited = kept_runs = 0
    for trial in range(150):
        grid, free = random_free_grid(rng, 3, 9, [0.0, 0.2, 0.35])
        if len(free) < 4:
            continue
        k = rng.randint(2, min(len(free) // 2, 14))
        cells = rng.sample(free, 2 * k)
        starts = {r: cells[r] for r in range(k)}
        goals = {r: cells[k + r] for r in range(k)}
        keep: dict[int, list[int]] = {}
        if rng.random() < 0.5:  # kept paths: a conflict-free plan of some robots, from a first pure-Python pass
            some = rng.sample(range(k), rng.randint(1, k - 1))
            first, left = prioritized_fallback(Domain(grid, backend="python"), {r: starts[r] for r in some},
                                               {r: goals[r] for r in some}, {}, protect_waiting=False)
            keep = {r: first[r] for r in some if r not in left and not any(
                c == starts[o] for o in starts if o not in some for c in first[r])}
            kept_runs += bool(keep)
        protect = rng.random() < 0.7
        budget = rng.choice([5, 50]) if trial % 5 == 0 else 100_000  # small budgets: searches that stop early
        out = []
        for backend in ("python", "native"):
            counts: dict[str, int] = {}
            paths, waiting = prioritized_fallback(Domain(grid, backend=backend), starts, goals, dict(keep),
                                                  max_expansions=budget, protect_waiting=protect, counts=counts)
            out.append((list(paths.items()), waiting, counts))
        assert out[0] == out[1], (trial, out)
        waited += bool(out[0][1])
    assert waited > 20 and kept_runs > 20


def test_native_kept_path_loop_equals_the_python_loop() -> None:
    """_valid_current keeps the same paths on both engines: random walks that run into each other, into robots
    that have no current path, into the starts of dropped robots, through cells that became obstacles, off the
    grid or by a jump (not intact), with new goals and with goals that moved."""
    _native_needed()
    rng = random.Random(12)
    dropped = kept = broken = 0
    for trial in range(300):
        grid, free = random_free_grid(rng, 3, 10, [0.0, 0.2])
        if len(free) < 4:
            continue
        k = rng.randint(2, min(len(free), 12))
        starts = dict(enumerate(rng.sample(free, k)))
        plain = Domain(grid, backend="python")
        current = {r: _walk(rng, plain, s, rng.randint(0, 10)) for r, s in starts.items() if rng.random() < 0.8}
        for p in current.values():
            if len(p) > 2 and rng.random() < 0.1:
                p[rng.randrange(1, len(p) - 1)] = rng.choice([rng.randrange(grid.size), -1, grid.size])
        goals = {r: current[r][-1] if r in current else starts[r] for r in starts}
        if rng.random() < 0.2:
            goals[rng.choice(list(starts))] = rng.choice(free)
        changed = {r for r in starts if rng.random() < 0.05}
        pool = [c for c in free if c not in starts.values()]
        obstacles = rng.sample(pool, min(len(pool), rng.choice([0, 0, 1, 3])))
        req = SimpleNamespace(starts=starts, goals=goals, current=current, changed=changed)
        doms = [Domain(grid, obstacles, backend=b) for b in ("python", "native")]
        got = [ConflictBasedPlanner._valid_current(req, d) for d in doms]
        assert list(got[0].items()) == list(got[1].items()), (trial, got)
        kept += len(got[0])
        dropped += len(current) - len(got[0])
        broken += len(ConflictBasedPlanner._candidates(req)) - len(ConflictBasedPlanner._intact(req, doms[0]))
    assert kept > 300 and dropped > 300 and broken > 30
