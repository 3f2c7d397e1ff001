"""The native and pure-Python engines return identical results: paths, costs, lower bounds, statuses, expansions.

Low level (A*, focal A*, MDDs, conflict tables) under random constraints, CBS/ECBS on tiny random instances (the
exhaustive-oracle instances of test_cbs.py) and on MovingAI instances. The planning tests also run on each
engine separately (conftest.py); this module compares them directly, in one process: each run builds its domains
with an explicit backend (``Domain(grid, backend=...)``), whatever the process default is. Also here: the seam
itself (a stale build is not used, the shared constants are checked, ``MRSCHED_PURE_PYTHON``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_cbs import tiny_instances

from mrsched.planning import engine
from mrsched.planning.cbs import ConflictSearch, cbs, ecbs
from mrsched.planning.lowlevel import ConflictTable, astar, focal_astar
from mrsched.planning.options import PLAN_DEFAULTS
from mrsched.planning.space import AgentSpace, Constraints, Domain
from mrsched.world.grid import Grid

COMPARES_ENGINES = True

pytestmark = pytest.mark.skipif(os.environ.get(engine.ENV) == "1", reason=f"{engine.ENV}=1: one engine only")


def both(fn):
    """``fn(backend)`` with the pure-Python backend, then with the native one (the default stays the opposite of
    the backend asked for, so a call that ignores its domain's backend shows as a difference or a failure)."""
    if not engine.available():
        pytest.fail(f"the native planning engine is not usable ({engine.why_not()})")
    try:
        engine.use("native")
        a = fn("python")
        engine.use("python")
        b = fn("native")
    finally:
        engine.reset()
    return a, b


def _key(res):
    return (res.status, res.paths, res.sum_of_costs, res.lower_bound, res.high_level_expanded,
            res.high_level_generated, res.low_level_expanded, res.reason)


@st.composite
def constrained_spaces(draw):
    """A small grid with obstacles, an agent, random vertex/edge/range/length constraints and other paths."""
    h, w = draw(st.integers(2, 5)), draw(st.integers(2, 6))
    rows = ["".join(draw(st.sampled_from("....@")) for _ in range(w)) for _ in range(h)]
    g = Grid.from_lines(rows)
    free = [c for c in range(g.size) if g.free[c]] or [0]
    if not g.free[free[0]]:
        g = Grid.from_lines(["." + rows[0][1:]] + rows[1:])
        free = [c for c in range(g.size) if g.free[c]]
    n = g.size
    start, goal = draw(st.sampled_from(free)), draw(st.sampled_from(free))
    cons = Constraints()
    for _ in range(draw(st.integers(0, 8))):
        t = draw(st.integers(1, 12))
        u = draw(st.sampled_from(free))
        kind = draw(st.sampled_from("vveb"))
        if kind == "v":
            cons = cons.with_vertex(t * n + u)
        elif kind == "e":
            nb = g.neighbors[u]
            if nb:
                cons = cons.with_edge((t * n + u) * n + draw(st.sampled_from(nb)))
        elif u != goal:
            cons = cons.with_block(u, t)
    if draw(st.booleans()):
        cons = cons.with_min_arrival(draw(st.integers(0, 10)))
    others = []
    for _ in range(draw(st.integers(0, 3))):
        p = [draw(st.sampled_from(free))]
        for _ in range(draw(st.integers(0, 8))):
            p.append(draw(st.sampled_from((*g.neighbors[p[-1]], p[-1]))))
        others.append(p)
    return g, start, goal, cons, others


@settings(max_examples=300, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(constrained_spaces(), st.sampled_from([1.0, 1.25, 1.5, 2.0]))
def test_low_level_searches_and_mdds_are_identical(inst, w):
    g, start, goal, cons, others = inst

    def run(backend):
        dom = Domain(g, backend=backend)
        space = AgentSpace(dom, start, goal, cons)
        cat = ConflictTable(dom.n)  # a pure-Python table: the native engine copies it
        for p in others:
            cat.add(p)
        a = astar(space, cat, 5_000)
        f = focal_astar(space, w, cat, 5_000)
        plain = astar(space)
        mdd = space.mdd(a.cost) if a.path is not None else None
        single = space.mdd_singles(a.cost).tolist() if a.path is not None else None
        return ([(r.status, r.path, r.cost, r.lb, r.expanded) for r in (a, f, plain)], mdd, single)

    py, nat = both(run)
    assert py == nat


@settings(max_examples=60, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(tiny_instances(), st.booleans(), st.booleans())
def test_cbs_and_ecbs_are_identical_on_tiny_instances(inst, prio, target):
    g, starts, goals = inst

    def run(backend):
        out = [_key(ConflictSearch(Domain(g, backend=backend), starts, goals, max_nodes=2_000, prioritize=prio,
                                   bypass=prio, heuristic=prio, target_reasoning=target).solve())]
        for w in (1.0, 1.2, 2.0):
            out.append(_key(ecbs(Domain(g, backend=backend), starts, goals, w=w, max_nodes=2_000,
                                 target_reasoning=target)))
        return out

    py, nat = both(run)
    assert py == nat


@settings(max_examples=40, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(tiny_instances())
def test_cbs_with_the_plan_defaults_is_identical_on_tiny_instances(inst):
    g, starts, goals = inst
    py, nat = both(lambda b: _key(cbs(Domain(g, backend=b), starts, goals, max_nodes=2_000, **PLAN_DEFAULTS["cbs"])))
    assert py == nat


def test_cbs_with_the_plan_defaults_is_identical_on_a_movingai_instance(mapf_instance):
    grid, entries = mapf_instance("random-32-32-20", 2, 40)
    starts, goals = [e.start for e in entries], [e.goal for e in entries]
    py, nat = both(lambda b: _key(cbs(Domain(grid, backend=b), starts, goals, max_nodes=20_000,
                                      **PLAN_DEFAULTS["cbs"])))
    assert py[0].value == "solved"
    assert py == nat


@pytest.mark.parametrize("mapname,agents,w", [
    ("random-32-32-20", 20, None), ("random-32-32-20", 50, 1.5), ("random-32-32-20", 50, 1.1),
    ("warehouse-10-20-10-2-1", 20, None), ("warehouse-10-20-10-2-1", 60, 1.5),
])
def test_movingai_instances_are_identical(mapf_instance, mapname, agents, w):
    grid, entries = mapf_instance(mapname, 1, agents)
    starts, goals = [e.start for e in entries], [e.goal for e in entries]

    def run(backend):
        if w is None:
            return _key(cbs(Domain(grid, backend=backend), starts, goals, max_nodes=20_000))
        return _key(ecbs(Domain(grid, backend=backend), starts, goals, w=w, max_nodes=20_000))

    py, nat = both(run)
    assert py[0].value == "solved"
    assert py == nat


def high_levels(fn):
    """``fn()`` with the Python high level, then with the native one, both over the native low level."""
    if not engine.available():
        pytest.fail(f"the native planning engine is not usable ({engine.ENV}: {engine.why_not()})")
    try:
        engine.use("native")
        engine.use_high_level("python")
        a = fn()
        engine.use_high_level("native")
        b = fn()
    finally:
        engine.use_high_level(None)
        engine.reset()
    return a, b


def _ran(res):
    return res.stats["high_level"]


@settings(max_examples=80, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(tiny_instances(), st.booleans(), st.booleans(), st.booleans(), st.booleans(), st.booleans(),
       st.integers(1, 60), st.booleans())
def test_native_high_level_matches_the_python_one_on_tiny_instances(inst, prio, target, disjoint, first, claim,
                                                                     budget, wdg):
    """Every native option combination of CBS and ECBS (explicit estimation search included): the same paths,
    costs, bounds, statuses, node and expansion counts and bypasses, also when a node or expansion budget ends the
    search (``budget``)."""
    g, starts, goals = inst
    cbs_opts = {"prioritize": prio, "bypass": prio, "heuristic": prio, "target_reasoning": target,
                "disjoint": disjoint, "target_first": first, "target_claim": claim, "corridor": claim,
                "rectangle": first, "wdg": wdg, "wdg_nodes": 1 + budget % 7}

    def run():
        out = []
        for limits in ({"max_nodes": 2_000}, {"max_nodes": budget}, {"max_expansions": budget * 3}):
            r = cbs(Domain(g), starts, goals, **limits, **cbs_opts)
            out.append((_key(r), r.stats["bypasses"]))
            for w, eecbs, ees in ((1.0, False, False), (1.2, prio, False), (2.0, True, False), (1.5, prio, True),
                                  (1.2, True, True)):
                r = ecbs(Domain(g), starts, goals, w=w, target_reasoning=target, prioritize=eecbs, bypass=eecbs,
                         ees=ees, **limits)
                out.append((_key(r), r.stats["bypasses"]))
        return out

    py, nat = high_levels(run)
    assert py == nat


@pytest.mark.parametrize("mapname,scen,agents,w,opts", [
    ("random-32-32-20", 1, 30, None, {}),
    ("random-32-32-20", 2, 40, None, {"disjoint": True, "target_first": True, "target_claim": True}),
    ("random-32-32-20", 1, 30, None, {"corridor": True}),
    ("random-32-32-20", 1, 30, None, {"rectangle": True}),
    ("random-32-32-20", 2, 40, None, PLAN_DEFAULTS["cbs"]),
    ("random-32-32-20", 1, 40, None, {**PLAN_DEFAULTS["cbs"], "wdg": True}),
    ("random-32-32-20", 2, 30, None, {"wdg": True, "wdg_nodes": 3}),
    ("warehouse-10-20-10-2-1", 1, 60, None, {**PLAN_DEFAULTS["cbs"], "wdg": True}),
    ("warehouse-10-20-10-2-1", 1, 40, None, PLAN_DEFAULTS["cbs"]),
    ("random-32-32-20", 1, 60, 1.5, {}),
    ("random-32-32-20", 2, 50, 1.2, {"prioritize": True, "bypass": True}),
    ("warehouse-10-20-10-2-1", 1, 100, 1.5, {}),
    ("random-32-32-20", 1, 60, 1.2, {"ees": True, "prioritize": True, "bypass": True}),
    ("warehouse-10-20-10-2-1", 1, 80, 1.1, {"ees": True}),
])
def test_native_high_level_matches_the_python_one_on_movingai(mapf_instance, mapname, scen, agents, w, opts):
    grid, entries = mapf_instance(mapname, scen, agents)
    starts, goals = [e.start for e in entries], [e.goal for e in entries]

    def run():
        if w is None:
            r = cbs(Domain(grid), starts, goals, max_nodes=20_000, **opts)
        else:
            r = ecbs(Domain(grid), starts, goals, w=w, max_nodes=20_000, **opts)
        return _key(r), r.stats["bypasses"], _ran(r)

    py, nat = high_levels(run)
    assert py[0][0].value == "solved"
    assert (py[2], nat[2]) == ("python", "native")
    assert py[:2] == nat[:2]


@pytest.mark.parametrize("mapname,agents,w,opts", [
    ("random-32-32-20", 30, None, PLAN_DEFAULTS["cbs"]),
    ("warehouse-10-20-10-2-1", 40, None, PLAN_DEFAULTS["cbs"]),
    ("warehouse-10-20-10-2-1", 60, 1.5, {}),
])
def test_the_hash_map_tables_give_what_the_dense_slices_give(mapf_instance, mapname, agents, w, opts):
    """The native searches keep parents and closed states in per-time slices, or, past their byte limit, run again
    on hash maps: every limit gives the same paths, costs and counts, a search that outgrows the slices midway
    included (a limit of 12 time steps)."""
    if not engine.available():
        pytest.fail(f"the native planning engine is not usable ({engine.why_not()})")
    from mrsched.planning import _native

    grid, entries = mapf_instance(mapname, 1, agents)
    starts, goals = [e.start for e in entries], [e.goal for e in entries]
    cells = grid.width * grid.height

    def run(limit):
        old = _native.dense_slice_limit(limit)
        try:
            if w is None:
                r = cbs(Domain(grid, backend="native"), starts, goals, max_nodes=20_000, **opts)
            else:
                r = ecbs(Domain(grid, backend="native"), starts, goals, w=w, max_nodes=20_000, **opts)
        finally:
            _native.dense_slice_limit(old)
        return _key(r), r.stats["bypasses"]

    engine.use("native")
    try:
        dense, hashed, switched = run(None), run(0), run(12 * cells * 16)
    finally:
        engine.reset()
    assert dense[0][0].value == "solved"
    assert dense == hashed == switched


@st.composite
def windowed_instances(draw):
    """A small grid with a few obstacles, 2-6 agents, 0-3 blocked cells (stationary robots: not a start, sometimes a
    goal) and a window of 1-6 steps."""
    h, w = draw(st.integers(3, 5)), draw(st.integers(3, 6))
    rows = ["".join(draw(st.sampled_from(".....@")) for _ in range(w)) for _ in range(h)]
    g = Grid.from_lines(rows)
    free = [c for c in range(g.size) if g.free[c]]
    k = draw(st.integers(min(2, len(free)), min(6, len(free))))
    order = draw(st.permutations(free))
    starts = list(order[:k])
    goals = list(draw(st.permutations(free))[:k])
    blocked = frozenset(order[k:k + draw(st.integers(0, min(3, len(free) - k)))])
    return g, starts, goals, blocked, draw(st.integers(1, 6))


@settings(max_examples=120, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(windowed_instances(), st.sampled_from([1.0, 1.2, 1.5, 2.0]), st.booleans(), st.integers(1, 40), st.booleans())
def test_windowed_ecbs_is_identical_on_both_high_levels(inst, w, eecbs, budget, ees):
    """Windowed ECBS (wecbs's search, on its domain without the precheck, so unreachable and blocked goals reach
    the search): the window's conflicts only, the blocked cells barred for all time; the same paths, costs, bounds,
    statuses, node and expansion counts and bypasses, also when a budget ends the search."""
    from mrsched.planning.wecbs import WindowedECBS, _WindowDomain

    g, starts, goals, blocked, window = inst

    def run():
        out = []
        for limits in ({"max_nodes": 2_000}, {"max_nodes": budget}, {"max_expansions": budget * 3}):
            r = WindowedECBS(_WindowDomain(g), starts, goals, window=window, blocked=blocked, w=w, prioritize=eecbs,
                             bypass=eecbs, ees=ees, **limits).solve()
            out.append((_key(r), r.stats["bypasses"], _ran(r)))
        return out

    py, nat = high_levels(run)
    assert [x[:2] for x in py] == [x[:2] for x in nat]
    assert {x[2] for x in py} == {"python"} and {x[2] for x in nat} == {"native"}


@pytest.mark.parametrize("agents,blocked,window,w,status", [(300, 40, 10, 1.2, "solved"), (100, 0, 20, 1.5, "solved"),
                                                             (250, 60, 10, 1.0, "node_budget")])
def test_windowed_ecbs_is_identical_on_a_crowded_warehouse(mapf_instance, agents, blocked, window, w, status):
    """wecbs's windowed search on warehouse-10-20-10-2-1 (the scenario's starts and goals; the next entries' starts
    in open cells, four free neighbours, as stationary robots, so no goal is walled off), as the lifelong planner
    sets it up: on both high levels, the same results, also when the node budget ends the search."""
    from mrsched.planning.wecbs import WindowedECBS, _WindowDomain

    grid, entries = mapf_instance("warehouse-10-20-10-2-1", 1, agents + blocked)
    starts, goals = [e.start for e in entries[:agents]], [e.goal for e in entries[:agents]]
    still = frozenset(e.start for e in entries[agents:] if len(grid.neighbors[e.start]) == 4) - set(goals)

    def run():
        r = WindowedECBS(_WindowDomain(grid), starts, goals, window=window, blocked=still, w=w, max_nodes=200,
                         max_expansions=200_000).solve()
        return _key(r), r.stats["bypasses"], _ran(r)

    py, nat = high_levels(run)
    assert py[0][0].value == status
    assert (py[2], nat[2]) == ("python", "native")
    assert py[:2] == nat[:2]


@pytest.mark.parametrize("agents", [30, 40])
def test_rectangle_checks_survive_the_mdd_cache_emptying_itself(mapf_instance, monkeypatch, agents):
    """The full-MDD cache of rectangle reasoning empties itself when full; with a cap of one entry it does so on
    every second MDD, i.e. while a rectangle check still holds the first agent's levels (the native engine once
    read them freed: a segfault at 40-50 agents, 4c517fc). Both high levels still return the same results."""
    from mrsched.planning import highlevel

    monkeypatch.setattr(highlevel, "MDD_LEVELS_CAP", 1)
    grid, entries = mapf_instance("random-32-32-20", 1, agents)
    starts, goals = [e.start for e in entries], [e.goal for e in entries]

    def run():
        r = cbs(Domain(grid), starts, goals, max_nodes=20_000, rectangle=True, corridor=True)
        return _key(r), r.stats["bypasses"], _ran(r)

    py, nat = high_levels(run)
    assert py[0][0].value == "solved"
    assert (py[2], nat[2]) == ("python", "native")
    assert py[:2] == nat[:2]


def test_a_search_the_native_high_level_does_not_know_runs_the_python_one(mapf_instance):
    """Every option of CBS, ECBS (EES included) and windowed ECBS runs on the native high level; a subclass of
    ECBS that does not say it is native (it may change what a node means) is refused, and the Python one runs it
    instead and says so (never a different search)."""
    from mrsched.planning.ecbs import ECBS
    from mrsched.planning.wecbs import WindowedECBS

    class Tweaked(ECBS):
        pass

    grid, entries = mapf_instance("random-32-32-20", 1, 12)
    starts, goals = [e.start for e in entries], [e.goal for e in entries]
    engine.use("native")
    try:
        assert _ran(cbs(Domain(grid), starts, goals, wdg=True)) == "native"
        assert _ran(ecbs(Domain(grid), starts, goals, w=1.5, ees=True)) == "native"
        assert WindowedECBS(Domain(grid), starts, goals, window=4).native_refusal() is None
        assert WindowedECBS(Domain(grid), starts, goals, window=4, ees=True).native_refusal() is None
        assert _ran(cbs(Domain(grid), starts, goals, **PLAN_DEFAULTS["cbs"])) == "native"
        assert _ran(cbs(Domain(grid), starts, goals)) == "native"
        assert _ran(cbs(Domain(grid, backend="python"), starts, goals)) == "python"
        tweaked = Tweaked(Domain(grid), starts, goals, w=1.5)
        assert tweaked.native_refusal() == "Tweaked has no native high level"
        assert _ran(tweaked.solve()) == "python"
    finally:
        engine.reset()


def test_conflict_table_kept_across_nodes_holds_only_its_paths():
    """Adding and removing paths in any order leaves exactly the counts of the paths still in it (both engines)."""
    import random

    from mrsched.planning.lowlevel import conflict_table

    rng = random.Random(3)
    paths = [[rng.randrange(30) for _ in range(rng.randint(1, 12))] for _ in range(40)]
    drops = [rng.randrange(i + 1) if rng.random() < 0.5 else None for i in range(len(paths))]
    probes = [(rng.randrange(30), rng.randrange(30), rng.randrange(14)) for _ in range(300)]

    def run(backend):
        kept, held = conflict_table(30, backend), []
        for p, drop in zip(paths, drops, strict=True):
            kept.add(p)
            held.append(p)
            if drop is not None:
                kept.add(held.pop(drop % len(held)), -1)
        fresh = conflict_table(30, backend)
        for p in held:
            fresh.add(p)
        return [kept.count(u, v, t) for u, v, t in probes], [fresh.count(u, v, t) for u, v, t in probes]

    (py_kept, py_fresh), (nat_kept, nat_fresh) = both(run)
    assert py_kept == py_fresh == nat_kept == nat_fresh


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(st.integers(1, 7), st.integers(1, 7), st.data())
def test_the_native_twin_has_the_moves_of_the_domain(h, w, data):
    """NativeDomain.from_grid makes the moves Domain.moves lists (free neighbours up, right, down, left, then the
    cell), with obstacles, and for a domain patched from a base one."""
    if not engine.available():
        pytest.fail(f"the native planning engine is not usable ({engine.why_not()})")
    from mrsched.planning import _native

    rows = ["".join(data.draw(st.sampled_from("...@")) for _ in range(w)) for _ in range(h)]
    g = Grid.from_lines(rows)
    free = [c for c in range(h * w) if g.free[c]]
    obs = data.draw(st.lists(st.sampled_from(free), max_size=4, unique=True)) if free else []
    base = Domain(g, backend="python")
    for dom in (base, Domain(g, obs, backend="python"), Domain(g, obs, base=base)):
        twin = _native.NativeDomain.from_grid(w, h, g.free.tobytes(), sorted(dom.obstacles))
        assert [tuple(twin.moves_of(c)) for c in range(h * w)] == [tuple(m) for m in dom.moves]
        for goal in free[:3]:
            assert twin.dist(goal) == dom.dist(goal)


@st.composite
def _path_pairs(draw):
    """Two paths on a 3x3 grid's cells (any steps; the table does not check moves) and a set of other paths."""
    cells = st.integers(0, 8)
    path = st.lists(cells, min_size=1, max_size=7)
    old = draw(path)
    new = draw(st.one_of(path, st.builds(lambda k, tail: old[:k] + tail, st.integers(0, len(old)),
                                         st.lists(cells, max_size=4)).filter(bool)))
    return old, new, draw(st.lists(path, max_size=3))


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(_path_pairs())
def test_conflict_table_replace_and_count_without_match_add_and_remove(case):
    """The native conflict table's two shortcuts give the counts of the long way: replace(old, new) those of
    add(old, -1), add(new, 1); count_without(p, ...) those of the table with p taken out."""
    if not engine.available():
        pytest.fail(f"the native planning engine is not usable ({engine.why_not()})")
    from mrsched.planning import _native

    old, new, others = case
    quick, slow, without = (_native.NativeCAT(9) for _ in range(3))
    for cat in (quick, slow, without):
        for p in others:
            cat.add(p)
    quick.add(old)
    slow.add(old)
    quick.replace(old, new)
    slow.add(old, -1)
    slow.add(new, 1)
    without.add(new)
    probes = [(u, v, t) for u in range(9) for v in range(9) for t in range(10)]
    assert [quick.count(*q) for q in probes] == [slow.count(*q) for q in probes]
    base = _native.NativeCAT(9)
    for p in others:
        base.add(p)
    assert [without.count_without(new, *q) for q in probes] == [base.count(*q) for q in probes]


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(st.dictionaries(st.tuples(st.integers(0, 12), st.integers(0, 12)).filter(lambda e: e[0] < e[1]),
                       st.integers(0, 4), max_size=24))
def test_native_vertex_cover_matches_the_reference(edges):
    """The WDG's edge-weighted vertex cover: the native one has the reference's value (exact or matching bound)."""
    from mrsched.planning import wdg

    ref, nat = both(lambda b: wdg.min_vertex_cover(edges, b))
    assert nat == ref


def test_corridor_searches_are_identical():
    """Corridor reasoning's searches (reasoning.py: distances avoiding cells, the earliest arrival avoiding cells,
    the earliest arrival not from inside a chain) return the same values on both engines under random constraints."""
    import random

    from mrsched.planning import reasoning

    rng = random.Random(5)
    lines = ["".join("@" if rng.random() < 0.2 else "." for _ in range(14)) for _ in range(12)]
    dom0 = Domain(Grid.from_lines(lines))
    free = [c for c in range(dom0.n) if dom0.is_free(c)]
    cases = []
    for _ in range(150):
        s, tg = rng.sample(free, 2)
        vertex = frozenset(rng.randrange(30) * dom0.n + rng.choice(free) for _ in range(rng.randint(0, 25)))
        block = {rng.choice(free): rng.randrange(30) for _ in range(rng.randint(0, 2))}
        cases.append((s, tg, Constraints(vertex, frozenset(), block), frozenset(rng.sample(free, rng.randint(0, 8))),
                      rng.sample(free, 4)))

    def run(backend):
        dom = Domain(dom0.grid, backend=backend)
        out = []
        for s, tg, cons, avoid, chain in cases:
            sp = AgentSpace(dom, s, tg, cons)
            h = reasoning._dist_avoiding(dom, tg, avoid)
            out.append((list(h), reasoning.earliest_arrival(sp, tg, avoid, h), reasoning.earliest_arrival(sp, tg),
                        reasoning.earliest_outside_arrival(sp, tg, chain, h)))
        return out

    py, nat = both(run)
    assert py == nat


def test_both_backends_run_side_by_side_in_one_process():
    """Two domains of one grid, one per backend, searched in turn: each keeps its own engine and the results agree;
    a domain made from a base takes the base's backend."""
    g = Grid.from_lines(["......", ".@@.@.", "......", ".@.@@.", "......"])
    if not engine.available():
        pytest.fail(f"the native planning engine is not usable ({engine.why_not()})")
    py, nat = Domain(g, backend="python"), Domain(g, backend="native")
    assert (py.backend.name, nat.backend.name) == ("python", "native")
    assert Domain(g, [7], base=py).backend is py.backend and Domain(g, [7], base=nat).backend is nat.backend
    for s, t in ((0, 29), (5, 24), (12, 17), (29, 0)):
        a, b = astar(AgentSpace(py, s, t)), astar(AgentSpace(nat, s, t))
        assert (a.status, a.path, a.expanded) == (b.status, b.path, b.expanded)
    assert nat._twin is not None and py._twin is None  # only the native domain built a compiled twin
    with pytest.raises(ValueError, match="unknown planning backend 'fortran'"):
        Domain(g, backend="fortran")


def test_check_constants_names_a_constant_that_differs():
    """The constants the extension exports are checked against the Python ones; a difference raises, naming it."""
    mod = engine.module()
    if mod is None:
        pytest.fail(f"the native planning engine is not usable ({engine.why_not()})")
    engine.check_constants(mod)  # the real build agrees

    class Drifted:
        def __getattr__(self, key):
            return getattr(mod, key)

    bad = Drifted()
    bad.INF = 1 << 62
    with pytest.raises(RuntimeError, match=r"_native\.INF is 4611686018427387904, the Python side has "):
        engine.check_constants(bad)
    bad = Drifted()
    bad.edge_key = lambda n, t, u, v: (t * n + v) * n + u
    with pytest.raises(RuntimeError, match="key encodings"):
        engine.check_constants(bad)


_PROBE = ("import mrsched.planning.space as s; from mrsched.world.grid import Grid; "
          "print(s.Domain(Grid.from_lines(['..'])).backend.name)")


def _probe(root: Path, **env: str) -> subprocess.CompletedProcess:
    full = {k: v for k, v in os.environ.items() if k != engine.ENV}
    return subprocess.run([sys.executable, "-c", _PROBE], cwd=root, capture_output=True, text=True, timeout=120,
                          env={**full, "PYTHONPATH": str(root), **env})


def test_a_stale_build_is_not_used(tmp_path):
    """A copy of the package whose C++ source changed after the build (one comment added): importing it says so in
    one warning line and plans on the Python backend; the untouched copy uses the native one."""
    import mrsched

    if not engine.available():
        pytest.fail(f"the native planning engine is not usable ({engine.why_not()})")
    shutil.copytree(Path(mrsched.__file__).parent, tmp_path / "mrsched",
                    ignore=shutil.ignore_patterns("__pycache__", "web", "msgs"))
    fresh = _probe(tmp_path)
    assert (fresh.returncode, fresh.stdout, fresh.stderr) == (0, "native\n", "")
    src = tmp_path / "mrsched" / "planning" / "native" / "lowlevel.cpp"
    src.write_text(src.read_text() + "// an edit after the build\n")
    stale = _probe(tmp_path)
    assert stale.returncode == 0 and stale.stdout == "python\n"
    lines = stale.stderr.splitlines()
    assert len(lines) == 1 and "stale build" in lines[0] and "pure-Python engine" in lines[0], stale.stderr
    forced = _probe(tmp_path, **{engine.ENV: "1"})  # forced pure Python: no warning, the stale build is not looked at
    assert (forced.returncode, forced.stdout, forced.stderr) == (0, "python\n", "")


# --- PIBT, LaCAM and the validator (src/mrsched/planning/native/pibt.cpp) ---------------------------------------
def _mapf_key(res):
    return (res.status, res.paths, res.sum_of_costs, res.makespan, res.lower_bound, res.high_level_expanded,
            res.high_level_generated, res.low_level_expanded, res.reason)


@st.composite
def pibt_instances(draw):
    """A small grid with walls (possibly in pieces) and up to half its free cells as agents, starts and goals."""
    h, w = draw(st.integers(2, 8)), draw(st.integers(2, 8))
    rows = ["".join(draw(st.sampled_from("...@")) for _ in range(w)) for _ in range(h)]
    g = Grid.from_lines(rows)
    free = [c for c in range(g.size) if g.free[c]]
    if len(free) < 2:
        g = Grid.from_lines(["." * w] * h)
        free = list(range(g.size))
    k = draw(st.integers(1, max(1, min(len(free) // 2, 10))))
    starts = draw(st.permutations(free))[:k]
    goals = draw(st.permutations(free))[:k]
    return g, starts, goals


@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(pibt_instances())
def test_pibt_and_lacam_are_identical_on_small_instances(inst):
    """Plans, costs, bounds, counters, statuses and reasons: solved, unsolved within the budget, infeasible."""
    from mrsched.planning.lacam import lacam_solve
    from mrsched.planning.pibt import pibt_solve

    g, starts, goals = inst
    py, nat = both(lambda b: (_mapf_key(lacam_solve(g, starts, goals, max_nodes=2_000, backend=b)),
                              _mapf_key(pibt_solve(g, starts, goals, max_steps=40, backend=b))))
    assert py == nat


def test_lacam_is_identical_on_a_crowded_warehouse():
    """A generated warehouse (shelf rows, aisles) with 300 agents: LaCAM's plan and counters on both engines."""
    import random

    from mrsched.planning.conflicts import validate
    from mrsched.planning.lacam import lacam_solve
    from mrsched.planning.pibt import pibt_solve

    rows = []
    for r in range(25):
        rows.append("".join("@" if r % 4 in (1, 2) and 2 <= c < 58 and c % 12 not in (0, 1) else "."
                            for c in range(60)))
    g = Grid.from_lines(rows)
    free = [c for c in range(g.size) if g.free[c]]
    rng = random.Random(7)
    starts, goals = rng.sample(free, 300), rng.sample(free, 300)
    py, nat = both(lambda b: (lacam_solve(g, starts, goals, backend=b), pibt_solve(g, starts, goals, backend=b)))
    assert py[0].status.value == "solved" and not validate(g, starts, goals, py[0].paths)
    assert [_mapf_key(r) for r in py] == [_mapf_key(r) for r in nat]


def test_native_distance_tables_and_draws_match_the_reference():
    """The native PIBT grid's (lazy) BFS tables equal Grid.dist, unreachable cells included; its tie-break draws
    are Python's random.Random's."""
    import random

    mod = engine.module()
    if mod is None:
        pytest.fail(f"the native planning engine is not usable ({engine.why_not()})")
    rng = random.Random(2)
    lines = ["".join("@" if rng.random() < 0.3 else "." for _ in range(17)) for _ in range(11)]
    lines[5] = "@" * 17  # two halves: every goal has unreachable cells
    g = Grid.from_lines(lines)
    pg = engine.get("native").native.pibt_grid(g)
    for goal in (c for c in range(g.size) if g.free[c]):
        assert pg.dist(goal) == [int(x) for x in g.dist(goal)]
    for seed in (0, 1, 5, 2**32 + 3):
        r = random.Random(seed)
        assert mod.py_random(seed, 1500) == [r.random() for _ in range(1500)]


@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(pibt_instances(), st.integers(0, 2**31), st.booleans())
def test_validator_findings_are_identical(inst, seed, check_goals):
    """Random (mostly invalid) plans: the same messages in the same order from both engines' validators."""
    import random

    from mrsched.planning.conflicts import validate

    g, starts, goals = inst
    rng = random.Random(seed)
    paths = []
    for s in starts:
        p = [s if rng.random() < 0.9 else rng.randrange(-1, g.size + 1)]
        for _ in range(rng.randint(0, 6)):
            here = p[-1]
            nb = g.neighbors[here] if 0 <= here < g.size else ()
            p.append(rng.choice((*nb, here)) if rng.random() < 0.9 or not nb else rng.randrange(g.size))
        paths.append(p if rng.random() < 0.97 else [])
    obstacles = rng.sample(range(g.size), rng.randint(0, 2))
    py, nat = both(lambda b: validate(g, starts, goals if check_goals else None, paths, obstacles, backend=b))
    assert py == nat


@settings(max_examples=40, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(pibt_instances(), st.integers(0, 3), st.integers(0, 2**20))
def test_lifelong_pibt_steps_are_identical(inst, still, seed):
    """The lifelong PIBTPlanner on each engine (the default engine decides its core) for 40 steps: robots standing
    still as obstacles, goals renewed on arrival, patience 2 so that detour tables around the stationary robots are
    made: the same paths, statuses and expansion counts every step."""
    import random

    from mrsched.planning import PlanRequest
    from mrsched.planning.pibt import PIBTPlanner

    g, starts, goals = inst
    free = [c for c in range(g.size) if g.free[c]]

    def run(backend):
        engine.use(backend)  # the planner's core follows the default engine, fixed at its first plan
        rng = random.Random(seed)
        planner = PIBTPlanner(patience=2, seed=seed % 5)
        k = min(still, len(starts) - 1)
        obstacles = frozenset(starts[:k])
        pos = dict(enumerate(starts[k:], start=k))
        goal = {r: goals[r] for r in pos}
        out = []
        for t in range(40):
            for r in pos:  # a robot on its goal (or with a goal under a stationary robot) gets a new one
                while goal[r] == pos[r] or goal[r] in obstacles:
                    goal[r] = rng.choice(free)
            req = PlanRequest(grid=g, t=t, starts=dict(pos), goals=dict(goal), changed=set(pos), current={},
                              obstacles=obstacles)
            res = planner.plan(req)
            out.append((res.status, res.fallback, res.expanded, sorted(res.paths.items())))
            pos.update({r: p[-1] for r, p in res.paths.items()})
        return out, planner.detours

    py, nat = both(run)
    assert py == nat
