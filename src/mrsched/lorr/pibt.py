"""PIBT for the rotation model (MAPF_T): priority inheritance on cells, then actions that respect headings.

Okumura et al., "Priority Inheritance with Backtracking for Iterative Multi-agent Path Finding" (AIJ 2022),
adapted as the LoRR start kit's default planner adapts it (the rule, not its code):

1. Each robot ranks its four neighbours and its own cell by the distance to its goal (from the shared per-goal
   distance cache), ties going to the neighbour that needs fewer turns; PIBT picks one target cell per robot,
   highest priority first, pushing lower robots out of the way (priority inheritance), with no two robots on
   one cell and no swaps.
2. A robot whose target is the cell in front moves forward; one whose target is beside or behind it turns
   towards it and stays; one that stays anyway turns towards its best neighbour.
3. A forward move into a cell whose robot does not leave becomes a wait, and so on back along the chain
   (cycles of robots each moving into the next one's cell all move).

Priority grows by one each step a robot is not at its goal and is reset (seeded draw in [0, 1)) when it
reaches it or is given a new goal. The ranking is computed for all robots at once in numpy; the inheritance is
a short Python loop over lists. ``plan`` is the whole interface, so a native implementation can replace it.
"""

from __future__ import annotations

import sys

import numpy as np

from mrsched.lorr.distances import UNREACHABLE, DistanceCache
from mrsched.lorr.grid import Grid
from mrsched.lorr.rules import CLOCKWISE, COUNTER, FORWARD, WAIT

_TURNS = np.array([[min((d - k) % 4, (k - d) % 4) for d in range(4)] for k in range(4)], dtype=np.int64)
STUCK_STEPS = 5  # a robot that has not left its cell for this many steps tries random neighbours
STAY = 4  # candidate code of "keep my cell"; 0..3 = the neighbour in that heading
_BIG = np.int64(1) << 40
# the action that turns heading k towards d (d == k: forward; opposite: clockwise)
_TURN_TO = np.array([[FORWARD if d == k else (CLOCKWISE if d in ((k + 1) % 4, (k + 2) % 4) else COUNTER)
                      for d in range(4)] for k in range(4)], dtype=np.int8)


class RotationPIBT:
    name = "pibt"

    def __init__(self, grid: Grid, cache: DistanceCache, n_robots: int, seed: int = 0) -> None:
        self.grid = grid
        self.cache = cache
        self.rng = np.random.default_rng(seed)
        self.priority = self.rng.random(n_robots)
        self._goals = np.full(n_robots, -2, dtype=np.int64)
        self._last = np.full(n_robots, -1, dtype=np.int64)
        self.stuck = np.zeros(n_robots, dtype=np.int64)  # steps in the same cell while having a goal
        limit = 4 * n_robots + 1000
        if sys.getrecursionlimit() < limit:
            sys.setrecursionlimit(limit)

    def rank(self, nodes: np.ndarray, headings: np.ndarray, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Candidate targets per robot, best first (n x 5): 0..3 the neighbour in that heading, 4 stay.

        Two orders: the robot's own (distance first, then turns) and the one it uses when pushed (turns first,
        then distance: a robot asked to make way leaves by the cell it can reach soonest).
        """
        n = nodes.size
        h = headings.astype(np.int64)
        nb = self.grid.nbr[nodes]
        blocked = nb == self.grid.n_nodes
        keys = np.empty((n, 5), dtype=np.int64)
        keys[:, :4] = 4 + _TURNS[h]  # robots without a goal: stay, else the neighbours needing fewest turns
        keys[:, STAY] = 0
        has = np.flatnonzero(goals >= 0)
        if has.size:
            s = self.cache.slots(goals[has])
            tab = self.cache.tables
            t_nb = tab[s[:, None], nb[has]].astype(np.int64)
            t_p = tab[s, nodes[has]].astype(np.int64)
            keys[has, :4] = t_nb * 4 + _TURNS[h[has]]
            keys[has, STAY] = t_p * 4 + 3
            keys[has, :4][t_nb >= UNREACHABLE] = _BIG
        keys[:, :4][blocked] = _BIG
        pushed = keys.copy()
        pushed[:, :4] = np.where(keys[:, :4] >= _BIG, _BIG, _TURNS[h] * (1 << 30) + keys[:, :4])
        pushed[:, STAY] = _BIG
        return np.argsort(keys, axis=1, kind="stable"), np.argsort(pushed, axis=1, kind="stable")

    def _update_priorities(self, nodes: np.ndarray, goals: np.ndarray) -> None:
        fresh = (goals < 0) | (nodes == goals) | (goals != self._goals)
        self.priority[~fresh] += 1.0
        reset = np.flatnonzero(fresh)
        self.priority[reset] = self.rng.random(reset.size)
        self._goals = goals.copy()

    def targets(self, nodes: np.ndarray, cand: list[list[int]], cand_pushed: list[list[int]]) -> list[int]:
        """PIBT's next cell for every robot (no vertex conflicts, no swaps)."""
        n_nodes = self.grid.n_nodes
        pos = nodes.tolist()
        nb = self.grid.nbr[nodes].tolist()
        occ = [-1] * (n_nodes + 1)
        for i, v in enumerate(pos):
            occ[v] = i
        reserved = [-1] * (n_nodes + 1)
        nxt = [-1] * len(pos)

        def solve(i: int, pushed: bool) -> bool:
            here = pos[i]
            for c in (cand_pushed[i] if pushed else cand[i]):
                v = here if c == STAY else nb[i][c]
                if v == n_nodes or reserved[v] != -1:
                    continue
                j = occ[v]
                if j != -1 and j != i and nxt[j] == here:
                    continue  # j moves into i's cell: a swap
                reserved[v] = i
                nxt[i] = v
                if j != -1 and j != i and nxt[j] == -1 and not solve(j, True):
                    reserved[v] = -1
                    nxt[i] = -1
                    continue
                return True
            return False

        for i in np.argsort(-self.priority, kind="stable").tolist():
            if nxt[i] == -1 and not solve(i, False):
                reserved[pos[i]] = i  # a root can always keep its cell; kept as a guard
                nxt[i] = pos[i]
        return nxt

    def plan(self, nodes: np.ndarray, headings: np.ndarray, goals: np.ndarray) -> np.ndarray:
        nodes = np.asarray(nodes, dtype=np.int64)
        goals = np.asarray(goals, dtype=np.int64)
        h = headings.astype(np.int64)
        order, order_pushed = self.prepare(nodes, h, goals)
        return self.actions(nodes, h, order, order_pushed)

    def prepare(self, nodes: np.ndarray, h: np.ndarray, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Priorities updated, and each robot's candidate orders (its own, stuck robots' shaken; when pushed)."""
        self._update_priorities(nodes, goals)
        order, order_pushed = self.rank(nodes, h, goals)
        self.stuck = np.where((nodes == self._last) & (goals >= 0) & (goals != nodes), self.stuck + 1, 0)
        self._last = nodes.copy()
        shaken = np.flatnonzero(self.stuck > STUCK_STEPS)
        if shaken.size:  # stuck robots try their open neighbours in a seeded random order
            noise = self.rng.random((shaken.size, 5))
            noise[:, STAY] = 2.0
            noise[:, :4][self.grid.nbr[nodes[shaken]] == self.grid.n_nodes] = 3.0
            order[shaken] = np.argsort(noise, axis=1)
        return order, order_pushed

    def actions(self, nodes: np.ndarray, h: np.ndarray, order: np.ndarray, order_pushed: np.ndarray) -> np.ndarray:
        """PIBT's targets, then the actions towards them (the reference; NativeRotationPIBT does this in C++)."""
        nxt = np.array(self.targets(nodes, order.tolist(), order_pushed.tolist()), dtype=np.int64)
        nb = self.grid.nbr[nodes]
        moving = nxt != nodes
        # heading towards the target (or, for a robot that stays, towards its best neighbour)
        want = np.where(moving, np.argmax(nb == nxt[:, None], axis=1), order[:, 0])
        stay_first = order[:, 0] == STAY
        want = np.where(~moving & stay_first, h, want)
        act = _TURN_TO[h, want]
        act = np.where(~moving & (act == FORWARD), WAIT, act).astype(np.int8)
        # a forward move stands only if the robot ahead leaves its cell too (a chain back from any that stays)
        fwd = np.flatnonzero(act == FORWARD)
        if fwd.size:
            occ = np.full(self.grid.n_nodes + 1, -1, dtype=np.int64)
            occ[nodes] = np.arange(nodes.size)
            ahead = dict(zip(fwd.tolist(), occ[nxt[fwd]].tolist(), strict=True))
            ok: dict[int, bool] = {}

            def stands(i: int) -> bool:
                if i in ok:
                    return ok[i]
                ok[i] = True  # provisional: a cycle of forward moves all move
                j = ahead[i]
                ok[i] = j == -1 or (j in ahead and stands(j))
                return ok[i]

            for i in fwd.tolist():
                if not stands(i):
                    act[i] = WAIT
        return act


class NativeRotationPIBT(RotationPIBT):
    """The same planner with its inheritance step and actions in C++ (``lorr_pibt.cpp``): identical actions.

    The ranking, priorities and seeded draws stay in numpy (the same code as the reference), so both draw the same
    random numbers; only ``actions`` differs, and tests/lorr/test_native.py compares the two step by step."""

    def __init__(self, grid: Grid, cache: DistanceCache, n_robots: int, seed: int = 0) -> None:
        from mrsched.lorr.distances import native_module

        super().__init__(grid, cache, n_robots, seed=seed)
        self._native = native_module()
        if self._native is None:
            raise RuntimeError("the native extension is not built (python setup.py build_ext --inplace)")

    def actions(self, nodes: np.ndarray, h: np.ndarray, order: np.ndarray, order_pushed: np.ndarray) -> np.ndarray:
        by_priority = np.argsort(-self.priority, kind="stable")
        return self._native.lorr_pibt_actions(self.grid.nbr, nodes, h, order, order_pushed, by_priority)
