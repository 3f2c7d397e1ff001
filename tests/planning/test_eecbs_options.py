"""The EECBS techniques as options: CBS stays optimal with each one on (exhaustive oracle), ECBS stays within w."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from test_cbs import joint_optimum, tiny_instances

from mrsched.planning.cbs import CBS, cbs, ecbs
from mrsched.planning.conflicts import validate
from mrsched.planning.space import Domain
from mrsched.planning.wdg import PairWeights, min_vertex_cover
from mrsched.types import Deadline, Status
from mrsched.world.grid import Grid


def solvable_optimum(g: Grid, starts: list[int], goals: list[int]) -> int | None:
    """The joint optimum of an instance plain CBS solves within 2 000 nodes (``None``: no joint plan exists).

    A few tiny dense instances take any CBS (with or without a technique) past every sensible budget; they say
    nothing about the techniques, so they are left out (``assume``) rather than waited for.
    """
    opt = joint_optimum(g, starts, goals)
    if opt is not None:
        assume(cbs(Domain(g), starts, goals, deadline=Deadline(30), max_nodes=2_000).status is Status.SOLVED)
    return opt


CBS_OPTIONS = [
    {"wdg": True},
    {"wdg": True, "prioritize": False},
    {"wdg": True, "bypass": False, "target_reasoning": False},
    {"corridor": True},
    {"corridor": True, "wdg": True},
    {"corridor": True, "prioritize": False, "bypass": False},
]


@pytest.mark.parametrize("opts", CBS_OPTIONS, ids=lambda o: ",".join(f"{k}={int(v)}" for k, v in o.items()))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
          database=None)
@given(inst=tiny_instances())
def test_cbs_with_technique_matches_exhaustive_search(opts, inst):
    g, starts, goals = inst
    opt = solvable_optimum(g, starts, goals)
    res = cbs(Domain(g), starts, goals, deadline=Deadline(30), max_nodes=2_000 if opt is None else 50_000, **opts)
    if opt is None:
        assert res.status is not Status.SOLVED
        return
    assert res.status is Status.SOLVED, res.reason
    assert validate(g, starts, goals, res.paths) == []
    assert res.sum_of_costs == opt


def test_wdg_solves_with_fewer_nodes_on_a_real_map(mapf_instance):
    grid, entries = mapf_instance("random-32-32-20", 1, 25)
    starts = [e.start for e in entries]
    goals = [e.goal for e in entries]
    plain = cbs(Domain(grid), starts, goals, deadline=Deadline(60))
    with_wdg = cbs(Domain(grid), starts, goals, deadline=Deadline(60), wdg=True)
    assert plain.status is Status.SOLVED and with_wdg.status is Status.SOLVED
    assert with_wdg.sum_of_costs == plain.sum_of_costs
    assert validate(grid, starts, goals, with_wdg.paths) == []
    assert with_wdg.high_level_expanded <= plain.high_level_expanded


def test_a_wdg_edge_weight_is_what_the_pair_pays_together_beyond_alone():
    # a T-junction: two agents swap ends of the bar, one must duck into the pocket
    g = Grid.from_lines(["@.@", "..."])
    starts, goals = [3, 5], [5, 3]
    search = CBS(Domain(g), starts, goals, deadline=Deadline(10), wdg=True)
    root = search._root()
    weights = PairWeights(search, max_nodes=1_000, cardinal_only=False)
    alone = sum(len(p) - 1 for p in root.paths)
    assert weights.weight(root, 0, 1, cardinal=False) == joint_optimum(g, starts, goals) - alone > 0
    assert weights.searches == 1
    weights.weight(root, 0, 1, cardinal=False)
    assert weights.searches == 1  # cached by the constraint sets
    lazy = PairWeights(search, max_nodes=1_000)  # the default: only pairs with a cardinal conflict are searched
    assert lazy.weight(root, 0, 1, cardinal=False) == 0 and lazy.searches == 0
    assert lazy.weight(root, 0, 1, cardinal=True) == joint_optimum(g, starts, goals) - alone


CORRIDOR = ["...@@@@@@...", "............", "...@@@@@@..."]  # two rooms joined by a corridor of 6 cells


def test_corridor_reasoning_splits_a_head_on_meeting_once():
    g = Grid.from_lines(CORRIDOR)
    starts, goals = [g.cell(1, 1), g.cell(1, 10)], [g.cell(1, 10), g.cell(1, 1)]
    opt = joint_optimum(g, starts, goals)
    plain = cbs(Domain(g), starts, goals, deadline=Deadline(60))
    with_corridor = cbs(Domain(g), starts, goals, deadline=Deadline(60), corridor=True)
    assert plain.status is Status.SOLVED and with_corridor.status is Status.SOLVED
    assert plain.sum_of_costs == with_corridor.sum_of_costs == opt
    assert validate(g, starts, goals, with_corridor.paths) == []
    assert with_corridor.high_level_expanded < plain.high_level_expanded


def test_corridor_geometry():
    from mrsched.planning.reasoning import corridor

    g = Grid.from_lines(CORRIDOR)
    chain, e1, e2 = corridor(Domain(g), g.cell(1, 5))
    assert sorted(chain) == [g.cell(1, c) for c in range(3, 9)]
    assert {e1, e2} == {g.cell(1, 2), g.cell(1, 9)}
    assert corridor(Domain(g), g.cell(1, 1)) is None  # a room cell
    assert corridor(Domain(Grid.from_lines(["..", ".."])), 0) is None  # a cycle of degree-2 cells


def _bfs_arrival(space, target, avoid, horizon=60):
    front, t = {space.start}, 0
    while t <= horizon:
        if target in front:
            return t
        t += 1
        front = {v for c in front for v in space.successors(c, t) if v not in avoid}
    return None


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(inst=tiny_instances(), data=st.data())
def test_earliest_arrival_matches_a_breadth_first_search(inst, data):
    from mrsched.planning.reasoning import earliest_arrival
    from mrsched.planning.space import INF, AgentSpace, Constraints

    g, starts, goals = inst
    free = [c for c in range(g.size) if g.free[c]]
    keys = data.draw(st.lists(st.tuples(st.integers(0, 6), st.sampled_from(free)), max_size=6))
    cons = Constraints(frozenset(t * g.size + c for t, c in keys if (t, c) != (0, starts[0])))
    space = AgentSpace(Domain(g), starts[0], goals[0], cons)
    target = data.draw(st.sampled_from(free))
    avoid = frozenset(data.draw(st.lists(st.sampled_from(free), max_size=2))) - {starts[0]}
    got = earliest_arrival(space, target, avoid)
    want = _bfs_arrival(space, target, avoid)
    assert (got if got < INF else None) == want


@pytest.mark.parametrize("edges,cover", [
    ({}, 0),
    ({(0, 1): 1}, 1),
    ({(0, 1): 2, (1, 2): 2}, 2),  # the middle agent takes both
    ({(0, 1): 1, (1, 2): 1, (0, 2): 1}, 2),  # a triangle
    ({(0, 1): 3, (1, 2): 1, (2, 3): 3}, 6),
    ({(0, 1): 2, (0, 2): 1, (0, 3): 1}, 2),  # a star
    ({(0, 1): 0, (2, 3): 1}, 1),  # a zero edge needs nothing
])
def test_edge_weighted_minimum_vertex_cover(edges, cover):
    assert min_vertex_cover(edges) == cover


def test_large_components_get_a_matching_bound_no_larger_than_the_cover():
    path = {(i, i + 1): 1 for i in range(15)}  # a path of 16 agents: cover 8, a matching finds 8 too
    assert min_vertex_cover(path) == 8
    clique = {(a, b): 1 for a in range(12) for b in range(a + 1, 12)}  # cover 11; matching bound 6
    assert 6 <= min_vertex_cover(clique) <= 11


ECBS_OPTIONS = [
    {},
    {"prioritize": True},
    {"bypass": True},
    {"ees": True},
    {"ees": True, "prioritize": True, "bypass": True},
]


@pytest.mark.parametrize("opts", ECBS_OPTIONS, ids=lambda o: ",".join(f"{k}={int(v)}" for k, v in o.items()) or "plain")
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
          database=None)
@given(inst=tiny_instances())
def test_ecbs_with_technique_stays_within_its_bound_on_oracle_instances(opts, inst):
    g, starts, goals = inst
    opt = solvable_optimum(g, starts, goals)
    if opt is None:
        return
    for w in (1.0, 1.3, 2.0):
        r = ecbs(Domain(g), starts, goals, w=w, deadline=Deadline(30), max_nodes=50_000, **opts)
        assert r.status is Status.SOLVED
        assert validate(g, starts, goals, r.paths) == []
        assert r.lower_bound <= opt <= r.sum_of_costs <= w * opt + 1e-9


@pytest.mark.parametrize("opts", ECBS_OPTIONS[1:], ids=lambda o: ",".join(f"{k}={int(v)}" for k, v in o.items()))
def test_ecbs_techniques_on_a_real_map_stay_within_the_bound(mapf_instance, opts):
    grid, entries = mapf_instance("random-32-32-20", 1, 20)
    starts = [e.start for e in entries]
    goals = [e.goal for e in entries]
    opt = cbs(Domain(grid), starts, goals, deadline=Deadline(60))
    assert opt.status is Status.SOLVED
    for w in (1.02, 1.2):
        r = ecbs(Domain(grid), starts, goals, w=w, deadline=Deadline(60), **opts)
        assert r.status is Status.SOLVED
        assert validate(grid, starts, goals, r.paths) == []
        assert r.lower_bound <= opt.sum_of_costs <= r.sum_of_costs <= w * opt.sum_of_costs + 1e-9


def test_ecbs_bypass_adopts_paths_instead_of_branching(mapf_instance):
    grid, entries = mapf_instance("random-32-32-20", 1, 60)
    starts = [e.start for e in entries]
    goals = [e.goal for e in entries]
    plain = ecbs(Domain(grid), starts, goals, w=1.2, deadline=Deadline(60))
    byp = ecbs(Domain(grid), starts, goals, w=1.2, deadline=Deadline(60), bypass=True)
    assert plain.status is Status.SOLVED and byp.status is Status.SOLVED
    assert byp.stats["bypasses"] > 0 and plain.stats["bypasses"] == 0
    assert validate(grid, starts, goals, byp.paths) == []
