"""The move executor's rule (``resolve_moves``) and the occupancy check, called directly on hand-made cells."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from mrsched.sim.moves import occupancy_problem, resolve_moves


def occupancy(pos, size=20):
    occ = [-1] * size
    for r, c in enumerate(pos):
        occ[c] = r
    return occ


def test_swap_is_refused():
    pos = [5, 6]
    out = resolve_moves([6, 5], occupancy(pos))
    assert out.moved == () and out.refused == (0, 1)


def test_followers_move_into_cells_being_vacated():
    pos = [5, 6, 7]
    out = resolve_moves([6, 7, 8], occupancy(pos))
    assert out.moved == (0, 1, 2) and out.refused == ()


def test_a_chain_behind_a_standing_robot_stays():
    pos = [5, 6, 7]
    out = resolve_moves([6, 7, -1], occupancy(pos))
    assert out.moved == () and out.refused == (0, 1)


def test_rotation_of_three_or_more_is_allowed():
    pos = [1, 2, 3, 4]
    out = resolve_moves([2, 3, 4, 1], occupancy(pos))
    assert out.moved == (0, 1, 2, 3)


def test_two_robots_into_one_cell_lower_id_goes_first():
    pos = [1, 3]
    out = resolve_moves([2, 2], occupancy(pos))
    assert out.moved == (0,) and out.refused == (1,)


def test_inputs_are_left_alone():
    want, occ = [2, 2], occupancy([1, 3])
    before = (list(want), list(occ))
    resolve_moves(want, occ)
    assert (want, occ) == before


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_moves_never_share_a_cell_or_swap(data):
    size = 12
    n = data.draw(st.integers(1, 8))
    pos = data.draw(st.lists(st.integers(0, size - 1), min_size=n, max_size=n, unique=True))
    want = [data.draw(st.sampled_from([-1, max(0, c - 1), min(size - 1, c + 1)])) for c in pos]
    want = [w if w != c else -1 for w, c in zip(want, pos, strict=True)]
    out = resolve_moves(want, occupancy(pos, size))
    assert set(out.moved).isdisjoint(out.refused)
    assert set(out.moved) | set(out.refused) == {r for r in range(n) if want[r] >= 0}
    after = [want[r] if r in out.moved else pos[r] for r in range(n)]
    assert len(set(after)) == n
    for a in out.moved:
        for b in out.moved:
            assert not (want[a] == pos[b] and want[b] == pos[a])


def test_occupancy_problems_are_named():
    free = [True] * 10
    free[9] = False
    assert occupancy_problem([1, 2], occupancy([1, 2], 10), free) is None
    assert "share a cell" in occupancy_problem([1, 1], occupancy([1], 10), free)
    assert "wall" in occupancy_problem([9], occupancy([9], 10), free)
    assert "occupancy" in occupancy_problem([1, 2], occupancy([1, 3], 10), free)
