"""The MAPF_T action model: moves, turns, and the three ways a step is invalid."""

from __future__ import annotations

import numpy as np

from mrsched.lorr.grid import Grid
from mrsched.lorr.rules import CLOCKWISE, COUNTER, FORWARD, WAIT, advance, first_violation


def grid(rows: list[str]) -> Grid:
    return Grid.from_passable(len(rows), len(rows[0]), np.array([ch != "@" for ch in "".join(rows)]))


def step(g: Grid, cells, heads, acts):
    nodes = g.nodes(cells).astype(np.int64)
    nxt, h = advance(g.nbr, nodes, np.array(heads, dtype=np.int8), np.array(acts, dtype=np.int8))
    return nodes, nxt, h


def test_forward_follows_the_heading_and_turns_keep_the_cell() -> None:
    g = grid(["...", "...", "..."])
    _, nxt, h = step(g, [4, 4, 4, 4], [0, 1, 2, 3], [FORWARD] * 4)
    assert g.cell_of[nxt].tolist() == [5, 7, 3, 1]  # east, south, west, north
    _, nxt, h = step(g, [4, 4, 4], [0, 0, 3], [CLOCKWISE, COUNTER, CLOCKWISE])
    assert g.cell_of[nxt].tolist() == [4, 4, 4] and h.tolist() == [1, 3, 0]


def test_moving_into_a_wall_or_off_the_map_or_across_a_row_end() -> None:
    g = grid([".@.", "..."])
    nodes, nxt, _ = step(g, [0], [0], [FORWARD])  # into '@'
    assert first_violation(nodes, nxt, g.n_nodes).kind == "unallowed move"
    nodes, nxt, _ = step(g, [2], [0], [FORWARD])  # east off the first row must not wrap to the next
    assert first_violation(nodes, nxt, g.n_nodes).kind == "unallowed move"
    nodes, nxt, _ = step(g, [4], [3], [FORWARD])  # north into the wall
    assert first_violation(nodes, nxt, g.n_nodes).kind == "unallowed move"


def test_vertex_and_edge_conflicts_but_following_is_allowed() -> None:
    g = grid(["...."])
    nodes, nxt, _ = step(g, [0, 2], [0, 2], [FORWARD, FORWARD])  # both into cell 1
    v = first_violation(nodes, nxt, g.n_nodes)
    assert (v.kind, v.robot, v.other) == ("vertex conflict", 1, 0)
    nodes, nxt, _ = step(g, [1, 2], [0, 2], [FORWARD, FORWARD])  # swap
    assert first_violation(nodes, nxt, g.n_nodes).kind == "edge conflict"
    nodes, nxt, _ = step(g, [0, 1], [0, 0], [FORWARD, FORWARD])  # a train
    assert first_violation(nodes, nxt, g.n_nodes) is None
    nodes, nxt, _ = step(g, [0, 1], [0, 0], [FORWARD, WAIT])  # into a robot that stays
    assert first_violation(nodes, nxt, g.n_nodes).kind == "vertex conflict"
