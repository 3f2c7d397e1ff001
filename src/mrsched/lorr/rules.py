"""The MAPF_T action model of LoRR 2024: forward, clockwise, counter-clockwise, wait; one action per robot per
step; a step is valid when no robot moves into a wall or off the map, no two robots end in one cell (vertex
conflict) and no two swap cells (edge conflict). A robot may follow another into the cell it leaves."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ACTIONS = "FRCW"  # action code = index: 0 forward, 1 clockwise, 2 counter-clockwise, 3 wait
FORWARD, CLOCKWISE, COUNTER, WAIT = 0, 1, 2, 3
CODE_OF = {a: k for k, a in enumerate(ACTIONS)}
_TURN = np.array([0, 1, 3, 0], dtype=np.int8)  # heading change per action code


@dataclass(frozen=True)
class Violation:
    """The first rule a step breaks: ``kind`` is 'unallowed move', 'vertex conflict' or 'edge conflict'."""

    kind: str
    robot: int
    other: int  # -1 when one robot is involved


def advance(nbr: np.ndarray, nodes: np.ndarray, headings: np.ndarray, actions: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and headings after ``actions``; a forward move into a wall lands on the sentinel node ``N``."""
    fwd = actions == FORWARD
    nxt = nodes.copy()
    nxt[fwd] = nbr[nodes[fwd], headings[fwd]]
    return nxt, ((headings + _TURN[actions]) % 4).astype(headings.dtype)


def first_violation(nodes: np.ndarray, nxt: np.ndarray, n_nodes: int) -> Violation | None:
    """The first broken rule of the step ``nodes -> nxt`` (robot order), or None; sentinel = a wall move."""
    wall = np.flatnonzero(nxt >= n_nodes)
    if wall.size:
        return Violation("unallowed move", int(wall[0]), -1)
    order = np.argsort(nxt, kind="stable")
    same = np.flatnonzero(nxt[order][1:] == nxt[order][:-1])
    if same.size:
        a, b = order[same[0]], order[same[0] + 1]
        return Violation("vertex conflict", int(max(a, b)), int(min(a, b)))
    moved = np.flatnonzero(nxt != nodes)
    if moved.size:
        # a swap: robot i goes u -> v while the robot that stood on v goes v -> u
        at = np.full(n_nodes + 1, -1, dtype=np.int64)
        at[nodes] = np.arange(nodes.size)
        j = at[nxt[moved]]
        hit = (j >= 0) & (j != moved)
        hit[hit] &= nxt[j[hit]] == nodes[moved[hit]]
        if hit.any():
            i = int(moved[np.flatnonzero(hit)[0]])
            return Violation("edge conflict", max(i, int(at[nxt[i]])), min(i, int(at[nxt[i]])))
    return None
