"""Rectangle reasoning (planning/rectangle.py): CBS stays optimal with it on, and a rectangle is split once."""

from __future__ import annotations

import random

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from test_cbs import check_cbs_against_oracle, joint_optimum, tiny_instances

from mrsched.planning.cbs import CBS, cbs
from mrsched.planning.conflicts import VERTEX, validate
from mrsched.planning.rectangle import _front, _sound_barrier, rectangle_branches
from mrsched.planning.space import Domain
from mrsched.types import Deadline, Status
from mrsched.world.grid import Grid

OPTIONS = [{"rectangle": True}, {"rectangle": True, "corridor": True, "wdg": True, "bypass": False}]


@st.composite
def crossing_instances(draw):
    """Two agents whose shortest paths cross a rectangle (one enters from the west, the other from the north, on
    one anti-diagonal, both heading south-east), mirrored at random, on 4 x 4-5 maps with ~10 % blocked cells
    elsewhere, sometimes with a third agent (4 x 4): rectangle reasoning fires on most of them."""
    h, w = 4, draw(st.integers(4, 5))
    r = draw(st.integers(1, min(h, w) - 2))
    pts = [(0, r), (r, 0)]
    gls = [(w - 1, draw(st.integers(r, h - 1))), (draw(st.integers(r, w - 1)), h - 1)]
    fx, fy = draw(st.booleans()), draw(st.booleans())
    pts = [((w - 1 - x) if fx else x, (h - 1 - y) if fy else y) for x, y in pts]
    gls = [((w - 1 - x) if fx else x, (h - 1 - y) if fy else y) for x, y in gls]
    fixed = {y * w + x for x, y in pts + gls}
    rows = ["".join("." if y * w + x in fixed or draw(st.integers(0, 9)) > 0 else "@" for x in range(w))
            for y in range(h)]
    g = Grid.from_lines(rows)
    starts, goals = [y * w + x for x, y in pts], [y * w + x for x, y in gls]
    assume(goals[0] != goals[1])
    free = [c for c in range(g.size) if g.free[c] and c not in starts and c not in goals]
    if w == 4 and len(free) >= 2 and draw(st.booleans()):  # a third agent (on 4 x 4: the oracle stays cheap)
        extra = draw(st.permutations(free))
        starts.append(extra[0])
        goals.append(extra[1])
    return g, starts, goals


def _check(inst, opts):
    check_cbs_against_oracle(*inst, **opts)


@pytest.mark.parametrize("opts", OPTIONS, ids=lambda o: ",".join(f"{k}={int(v)}" for k, v in o.items()))
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
          database=None)
@given(inst=crossing_instances())
def test_cbs_with_rectangle_matches_exhaustive_search(opts, inst):
    _check(inst, opts)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
          database=None)
@given(inst=tiny_instances())
def test_cbs_with_rectangle_matches_exhaustive_search_on_tiny_maps(inst):
    _check(inst, {"rectangle": True})


def test_rectangle_keeps_the_optimum_of_plain_cbs_on_random_instances():
    # open 10x10 grids, 12-20 agents: plain CBS solves them all; with rectangle reasoning the costs are equal and
    # the high level needs fewer nodes in total
    rng = random.Random(11)
    g = _open(10)
    nodes = {"plain": 0, "rect": 0}
    for _ in range(15):
        cells = list(range(g.size))
        rng.shuffle(cells)
        k = rng.randint(12, 20)
        starts, goals = cells[:k], cells[k:2 * k]
        plain = cbs(Domain(g), starts, goals, deadline=Deadline(20), max_nodes=20_000)
        rect = cbs(Domain(g), starts, goals, deadline=Deadline(20), max_nodes=20_000, rectangle=True)
        assert plain.status is Status.SOLVED and rect.status is Status.SOLVED
        assert rect.sum_of_costs == plain.sum_of_costs
        assert validate(g, starts, goals, rect.paths) == []
        nodes["plain"] += plain.high_level_expanded
        nodes["rect"] += rect.high_level_expanded
    assert nodes["rect"] < nodes["plain"]


def _open(n: int) -> Grid:
    return Grid.from_lines(["." * n] * n)


def test_a_cardinal_rectangle_is_split_once():
    g = _open(8)
    xy = lambda x, y: g.cell(y, x)  # noqa: E731
    starts, goals = [xy(0, 1), xy(1, 0)], [xy(6, 5), xy(5, 6)]
    plain = cbs(Domain(g), starts, goals, deadline=Deadline(30))
    rect = cbs(Domain(g), starts, goals, deadline=Deadline(30), rectangle=True)
    assert plain.sum_of_costs == rect.sum_of_costs == joint_optimum(g, starts, goals)
    assert rect.high_level_expanded == 2 < plain.high_level_expanded


def test_barriers_lie_on_the_far_column_and_row_at_their_on_time_times():
    g = _open(8)
    xy = lambda x, y: g.cell(y, x)  # noqa: E731
    starts, goals = [xy(0, 1), xy(1, 0)], [xy(6, 5), xy(5, 6)]
    search = CBS(Domain(g), starts, goals, deadline=Deadline(30), rectangle=True)
    root = search.root()
    c = next(c for c in root.conflicts if c[0] == VERTEX)
    branches = rectangle_branches(search, root, c)
    assert branches is not None
    n = g.size
    got = {i: sorted(divmod(key, n) for key in keys) for i, kind, keys, _ in branches}
    assert {kind for _, kind, _, _ in branches} == {"V"}
    # Rs = (1, 1), Rg = (5, 5): agent 0 (from the west) barred from column x = 5, agent 1 from row y = 5,
    # each cell at time x + y - 1 (both start on the anti-diagonal x + y = 1 at time 0)
    assert got[0] == [(5 + y - 1, xy(5, y)) for y in range(1, 6)]
    assert got[1] == [(x + 5 - 1, xy(x, 5)) for x in range(1, 6)]


def test_a_barrier_cell_the_agent_could_reach_on_time_another_way_is_dropped():
    dom = Domain(_open(8))
    # the agent started at (0, 0) and is at (2, 0) at time 3 (it waited once): at time 3 it could as well be at
    # (3, 0), one step ahead of its front, and reach any cell of a column to the east on time without crossing
    front = _front(dom, 0, 3, 1, 1, 2, {})
    assert (3, 0) in front and (2, 0) in front and (0, 0) not in front
    barrier = [(5, y, 3 + 5 + y - 2) for y in range(0, 3)]
    assert _sound_barrier(front, 2, 3, True, (2, 0), barrier) == []
    # without the wait (at (2, 0) at time 2) nothing is ahead of the front, and the cells on its side are fine
    front = _front(dom, 0, 2, 1, 1, 2, {})
    assert all(x + y == 2 for x, y in front)
    on_side = [(x, y) for x, y in front if x <= 2 and y >= 0]
    assert on_side and _sound_barrier(front, 2, 2, True, (2, 1), barrier) != barrier  # (2,0) is south of Rs.Y=1
    assert _sound_barrier([(2, 0)], 2, 2, True, (2, 0), barrier) == barrier


def test_the_rectangle_memos_stay_under_their_cap(monkeypatch):
    import mrsched.planning.rectangle as rectangle
    from mrsched.planning import engine

    monkeypatch.setattr(rectangle, "MAX_MEMO", 5)
    monkeypatch.setattr(engine, "_high_level", "python")  # the Python high level's memos (the native one's are its own)
    rng = random.Random(3)
    g = _open(10)
    cells = list(range(g.size))
    rng.shuffle(cells)
    search = CBS(Domain(g), cells[:16], cells[16:32], deadline=Deadline(20), max_nodes=20_000, rectangle=True)
    assert search.solve().status is Status.SOLVED
    assert 0 < search.memo_sizes()["rectangle"] <= 6
    # the fronts memo fills on crossing agents (4 fronts uncapped): with a cap of 1 it is cleared and stays small
    monkeypatch.setattr(rectangle, "MAX_MEMO", 1)
    g = _open(8)
    xy = lambda x, y: g.cell(y, x)  # noqa: E731
    starts, goals = [xy(0, 1), xy(1, 0), xy(0, 3), xy(3, 0)], [xy(6, 5), xy(5, 6), xy(7, 6), xy(6, 7)]
    search = CBS(Domain(g), starts, goals, deadline=Deadline(20), rectangle=True)
    assert search.solve().status is Status.SOLVED
    assert 0 < search.memo_sizes()["rectangle_fronts"] <= 2
