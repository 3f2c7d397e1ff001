"""Corridor reasoning (planning/reasoning.py) with starts and goals inside corridors: optimal on the exhaustive
oracle, a goal inside a corridor is split on once, and the earliest arrival from outside may dip into the chain."""

from __future__ import annotations

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from test_cbs import check_cbs_against_oracle, joint_optimum

from mrsched.planning.cbs import CBS, cbs
from mrsched.planning.conflicts import validate
from mrsched.planning.reasoning import (
    _outside_table,
    corridor,
    corridor_branches,
    earliest_arrival,
    earliest_outside_arrival,
)
from mrsched.planning.space import INF, AgentSpace, Constraints, Domain
from mrsched.types import Deadline, Status
from mrsched.world.grid import Grid


@st.composite
def corridor_instances(draw):
    """Two rooms joined by a corridor of 2-4 cells (sometimes a second way round), 2-3 agents, half the goals
    inside the corridor."""
    length, room = draw(st.integers(2, 4)), draw(st.integers(1, 2))
    row = draw(st.integers(0, 1))
    rows = ["." * room + ("." * length if y == row else "@" * length) + "." * room for y in range(2)]
    if draw(st.booleans()):
        rows.append("." * len(rows[0]))
    g = Grid.from_lines(rows)
    free = [c for c in range(g.size) if g.free[c]]
    inside = [g.cell(row, room + i) for i in range(length)]
    k = draw(st.integers(2, 3)) if g.size <= 18 else 2
    cells = draw(st.permutations(free))
    starts = list(cells[:k])
    goals: list[int] = []
    for _ in range(k):
        pool = [c for c in (inside if draw(st.booleans()) else free) if c not in goals] or \
            [c for c in free if c not in goals]
        goals.append(draw(st.sampled_from(pool)))
    return g, starts, goals


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
          database=None)
@given(inst=corridor_instances(), rect=st.booleans())
def test_corridor_reasoning_with_goals_in_corridors_matches_exhaustive_search(inst, rect):
    g, starts, goals = inst
    assume(len(set(goals)) == len(goals))
    check_cbs_against_oracle(g, starts, goals, corridor=True, rectangle=rect)


ROOMS = ["...@@@@@@...", "............", "...@@@@@@..."]  # two rooms joined by a corridor of 6 cells


def test_a_goal_inside_a_corridor_is_split_on_once():
    # agent 0 heads for a cell deep inside a corridor of 8 cells, agent 1 crosses the whole corridor the other way
    g = Grid.from_lines(["...@@@@@@@@...", "..............", "...@@@@@@@@..."])
    starts, goals = [g.cell(1, 0), g.cell(1, 13)], [g.cell(1, 9), g.cell(0, 0)]
    search = CBS(Domain(g), starts, goals, deadline=Deadline(30), corridor=True)
    root = search.root()
    branches = corridor_branches(search, root, root.conflicts[0])
    assert branches is not None  # the stretch to cross ends at agent 0's goal and at the corridor's west end
    assert {(i, kind, cell) for i, kind, cell, _ in branches} == {(0, "r", goals[0]), (1, "r", g.cell(1, 2))}
    plain = cbs(Domain(g), starts, goals, deadline=Deadline(30))
    with_corridor = search.solve()
    assert plain.sum_of_costs == with_corridor.sum_of_costs == 33
    assert validate(g, starts, goals, with_corridor.paths) == []
    assert with_corridor.high_level_expanded < plain.high_level_expanded  # 326 against 1024


def test_corridor_target_split_delays_the_agent_resting_in_the_corridor():
    # agent 0 sits down in the corridor early; agent 1 must come through it (the other way round is closed)
    g = Grid.from_lines(["...@@@@@@...", "............"])
    starts, goals = [g.cell(1, 4), g.cell(1, 0)], [g.cell(1, 5), g.cell(1, 11)]
    search = CBS(Domain(g), starts, goals, deadline=Deadline(30), corridor=True)
    root = search.root()
    target = next(c for c in root.conflicts if c[1] == 0 or c[2] == 0)
    branches = corridor_branches(search, root, target)
    assert branches is not None
    kinds = {(i, kind) for i, kind, _, _ in branches}
    assert kinds == {(0, "l"), (1, "r")}
    res = search.solve()
    assert res.status is Status.SOLVED and res.sum_of_costs == joint_optimum(g, starts, goals)


def test_the_earliest_arrival_from_outside_may_dip_into_the_corridor():
    # at time 1 the agent may be nowhere outside the corridor: it steps in and back out, then goes round
    g = Grid.from_lines([*ROOMS, "." * 12])
    dom = Domain(g)
    chain, e1, e2 = corridor(dom, g.cell(1, 5))
    start = e1
    n = dom.n
    outside = [c for c in dom.neighbors[start] if c not in chain]
    cons = Constraints(frozenset(n + c for c in [start, *outside]))
    space = AgentSpace(dom, start, e2, cons)
    cells = frozenset(chain)
    assert earliest_arrival(space, e2, cells) == INF  # the old way: never entering the corridor
    t = earliest_outside_arrival(space, e2, chain, _outside_table(dom, chain, e1, e2, e2))
    assert t < INF and t == 2 + _outside_table(dom, chain, e1, e2, e2)[e1]


def test_the_outside_distance_tables_stay_under_their_cap(monkeypatch):
    import mrsched.planning.reasoning as reasoning
    from mrsched.planning import engine

    monkeypatch.setattr(reasoning, "MAX_TABLES", 1)
    monkeypatch.setattr(engine, "_high_level", "python")  # the Python high level's memos (the native one's are its own)
    g = Grid.from_lines(["...@@@@@@@@...", "..............", "...@@@@@@@@..."])
    starts, goals = [g.cell(1, 0), g.cell(1, 13)], [g.cell(1, 9), g.cell(0, 0)]
    search = CBS(Domain(g), starts, goals, deadline=Deadline(30), corridor=True)
    assert search.solve().sum_of_costs == 33
    assert search.memo_sizes()["corridor_dist"] == 1
