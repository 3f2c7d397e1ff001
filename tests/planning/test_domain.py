"""The grid domain's tables: a domain patched from an obstacle-free one equals one built from scratch, and the
corridor-order precheck, which stops at the first junction, agrees with a search of each whole component."""

from __future__ import annotations

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mrsched.planning.space import INF, Domain
from mrsched.world.grid import Grid


@st.composite
def grids(draw):
    """4 x 4 to 8 x 8 maps, 0-60 % blocked: corridors, junctions, cycles and dead ends all occur."""
    h, w = draw(st.integers(4, 8)), draw(st.integers(4, 8))
    density = draw(st.integers(0, 6))
    return Grid.from_lines(["".join("@" if draw(st.integers(0, 9)) < density else "." for _ in range(w))
                            for _ in range(h)])


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(grids(), st.data())
def test_a_domain_patched_from_the_obstacle_free_one_equals_a_fresh_one(g, data):
    free = [c for c in range(g.size) if g.free[c]]
    obstacles = frozenset(data.draw(st.lists(st.sampled_from(free), max_size=8))) if free else frozenset()
    fresh, patched = Domain(g, obstacles), Domain(g, obstacles, base=Domain(g))
    assert [tuple(x) for x in patched.neighbors] == [tuple(x) for x in fresh.neighbors]
    assert patched.moves == fresh.moves


def _whole_components(dom: Domain, starts: list[int], goals: list[int]) -> str | None:
    """The reference: search each start's whole component, then check the order in the simple paths (positions
    taken from the distance to one end, not by walking the path as the precheck does)."""
    nb = dom.neighbors
    comp_of: dict[int, int] = {}
    for s in starts:
        if s in comp_of:
            continue
        cells, stack, comp_of[s] = [s], [s], s
        while stack:
            c = stack.pop()
            for v in nb[c]:
                if v not in comp_of:
                    comp_of[v] = s
                    cells.append(v)
                    stack.append(v)
        ends = [c for c in cells if len(nb[c]) <= 1]
        if any(len(nb[c]) > 2 for c in cells) or not ends:
            continue
        order = dom.dist(ends[0])  # along a simple path, the distance from one end is the position on it
        members = [i for i, c in enumerate(starts) if comp_of.get(c) == s]
        if sorted(members, key=lambda i: order[starts[i]]) != sorted(members, key=lambda i: order[goals[i]]):
            return f"agents {sorted(members, key=lambda i: order[starts[i]])} are in a corridor"
    return None


@settings(max_examples=300, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.filter_too_much])
@given(grids(), st.data())
def test_the_corridor_order_precheck_agrees_with_searching_whole_components(g, data):
    free = [c for c in range(g.size) if g.free[c]]
    if len(free) < 2:
        return
    k = data.draw(st.integers(2, min(6, len(free))))
    starts = data.draw(st.permutations(free))[:k]
    goals = data.draw(st.permutations(free))[:k]
    dom = Domain(g)
    assume(all(dom.dist(gl)[st_] < INF for st_, gl in zip(starts, goals, strict=True)))  # as precheck ensures
    got, want = dom.corridor_order_problem(starts, goals), _whole_components(dom, starts, goals)
    assert (got is None) == (want is None)
    if got is not None:
        assert got.startswith(want)
