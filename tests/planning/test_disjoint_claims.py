"""Disjoint splitting, target claims and target conflicts first (CBS options ``disjoint``, ``target_claim``,
``target_first``): CBS stays optimal with each, the two children of a split share no solution, a positive
constraint or a claim settles later conflicts with one child, and the techniques fire on benchmark instances."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_cbs import check_cbs_against_oracle, tiny_instances

from mrsched.planning.cbs import CBS, cbs
from mrsched.planning.conflicts import TARGET, VERTEX, validate
from mrsched.planning.options import PLAN_DEFAULTS
from mrsched.planning.space import AgentSpace, Constraints, Domain
from mrsched.types import Deadline, Status
from mrsched.world.grid import Grid

OPTIONS = [{"disjoint": True}, {"target_claim": True}, {"target_first": True, "target_claim": True},
           {"disjoint": True, "bypass": False, "prioritize": False, "heuristic": False},
           {**PLAN_DEFAULTS["cbs"], "wdg": True}]


@pytest.mark.parametrize("opts", OPTIONS, ids=lambda o: ",".join(f"{k}={int(v)}" for k, v in o.items()))
@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
          database=None)
@given(inst=tiny_instances())
def test_cbs_with_the_technique_matches_exhaustive_search(opts, inst):
    check_cbs_against_oracle(*inst, **opts)


@st.composite
def busy_instances(draw):
    """3 x 3 to 3 x 4 maps with 3-4 agents, most of them rotations (every agent heads for another's start): the
    conflicts that disjoint splitting and target claims act on are common here."""
    w = draw(st.integers(3, 4))  # (4 agents on 3 x 3 at most: the exhaustive oracle stays within its budget)
    rows = ["".join("." if draw(st.integers(0, 7)) > 0 else "@" for _ in range(w)) for _ in range(3)]
    g = Grid.from_lines(rows)
    free = [c for c in range(g.size) if g.free[c]]
    k = min(draw(st.integers(3, 4)) if w == 3 else 3, len(free))
    cells = list(draw(st.permutations(free)))
    starts = cells[:k]
    goals = starts[1:] + starts[:1] if draw(st.integers(0, 3)) else cells[-k:]
    return g, starts, goals


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
          database=None)
@given(inst=busy_instances())
def test_plan_defaults_match_exhaustive_search_on_busy_instances(inst):
    g, starts, goals = inst
    if len(starts) < 2:
        return
    check_cbs_against_oracle(g, starts, goals, **PLAN_DEFAULTS["cbs"])


def test_disjoint_children_share_no_solution_and_the_positive_constraint_settles_later_conflicts():
    g = Grid.from_lines(["...", "...", "..."])
    s = CBS(Domain(g), [3, 1], [5, 7], disjoint=True)  # they cross the centre (cell 4) at t = 1
    root = s.root()
    (c,) = [c for c in root.conflicts if c[0] == VERTEX]
    _kind, a, b, t, u, _v = c
    first, second = s._disjoint_children(root, c, s._cat(root.paths))
    assert first.paths[a][t] != u and first.pos is None  # a keeps out
    assert second.paths[a] is root.paths[a] and second.paths[b][t] != u  # a stays there, b keeps out
    assert second.pos[a] == {(t, u)} and not second.pos[b]
    # the positive constraint, as negative ones: every other cell a could reach by t is barred at t
    def space(cons):
        return AgentSpace(s.dom, s.starts[a], s.goals[a], cons)

    assert space(second.cons[a]).mdd(len(second.paths[a]) - 1)[t] == {u}
    assert space(second.cons[a]).mdd(4)[t] == {u}  # on longer paths too
    assert space(first.cons[a]).mdd(4)[t] != {u}
    key = s.dom.vertex_key(t, u)
    assert s._settled(second, (VERTEX, a, b, t, u, u)) == (b, "v", key, 0)
    assert s._settled(second, (VERTEX, b, a, t, u, u)) == (b, "v", key, 0)
    assert s._settled(second, (VERTEX, a, b, t + 1, u, u)) is None
    both = list(second.pos)
    both[b] = frozenset({(t, u)})
    second.pos = both
    assert s._settled(second, c)[0] == -1  # both must be there: no solution below
    res = cbs(Domain(g), [3, 1], [5, 7], disjoint=True)
    assert res.status is Status.SOLVED and res.sum_of_costs == 5


def test_a_target_claim_settles_a_later_target_conflict_with_any_agent():
    g = Grid.from_lines(["...", "..."])
    s = CBS(Domain(g), [1, 0, 5], [1, 2, 3], target_claim=True)  # agent 0 rests on its goal 1, agent 1 passes it
    root = s.root()
    c = next(c for c in root.conflicts if c[0] == TARGET and c[1] == 0 and c[2] == 1)
    t = c[3]
    first, second = s._target_children(root, c, s._cat(root.paths))
    assert first.cons[0].min_arrival == t + 1 and first.claims is None
    assert second.claims == {1: t} and 1 not in second.paths[1][t:]
    assert s._settled(second, (TARGET, 0, 2, t + 2, 1, 1)) == (2, "b", 1, t)  # any agent keeps off from t on
    assert s._settled(second, (TARGET, 0, 2, t - 1, 1, 1)) is None  # before the claim: split as usual
    assert s._settled(first, (TARGET, 0, 2, t + 2, 1, 1)) is None


def test_the_techniques_fire_on_a_benchmark_instance_and_keep_the_optimum(mapf_instance, monkeypatch):
    grid, entries = mapf_instance("random-32-32-20", 1, 40)
    starts, goals = [e.start for e in entries], [e.goal for e in entries]
    fired = {"disjoint": 0, "claim": 0}
    dc, tc = CBS._disjoint_children, CBS._target_children

    def spy_dc(self, *a):
        fired["disjoint"] += 1
        return dc(self, *a)

    def spy_tc(self, *a):
        fired["claim"] += 1
        return tc(self, *a)

    monkeypatch.setattr(CBS, "_disjoint_children", spy_dc)
    monkeypatch.setattr(CBS, "_target_children", spy_tc)
    from mrsched.planning import engine

    monkeypatch.setattr(engine, "_high_level", "python")  # the spies watch the Python high level (the reference)
    res = cbs(Domain(grid), starts, goals, deadline=Deadline(120), **PLAN_DEFAULTS["cbs"])
    assert res.status is Status.SOLVED and validate(grid, starts, goals, res.paths) == []
    assert res.sum_of_costs == 837  # the optimum plain CBS proves (docs/results/planners.runs.csv)
    assert fired["disjoint"] > 0 and fired["claim"] > 0


@st.composite
def constraint_chains(draw):
    """A goal and a chain of with_vertex / with_edge / with_block / with_min_arrival on a 3 x 3 grid (n = 9)."""
    goal = draw(st.integers(0, 8))
    ops = draw(st.lists(st.tuples(st.sampled_from("vebm"), st.integers(0, 12), st.integers(0, 8)), max_size=10))
    return goal, ops


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(constraint_chains())
def test_a_child_constraint_set_derives_the_same_times_as_a_fresh_one(chain):
    goal, ops = chain
    dom = Domain(Grid.from_lines(["...", "...", "..."]))
    cons = Constraints()
    AgentSpace(dom, 0, goal, cons)  # the parent's times are known
    for op, t, cell in ops:
        if op == "v":
            cons = cons.with_vertex(dom.vertex_key(t, cell))
        elif op == "e":
            cons = cons.with_edge(dom.edge_key(max(t, 1), cell, dom.neighbors[cell][0]))
        elif op == "b":
            cons = cons.with_block(cell, t)
        else:
            cons = cons.with_min_arrival(t)
        derived = AgentSpace(dom, 0, goal, cons)
        fresh = AgentSpace(dom, 0, goal, Constraints(cons.vertex, cons.edge, dict(cons.block_from), cons.min_arrival))
        assert (derived.goal_min_t, derived.t_static) == (fresh.goal_min_t, fresh.t_static)
