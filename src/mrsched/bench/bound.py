"""The offline bound of a finished run: the least Σ W·p each drop point could have had for that run's arrivals.

At one drop point the fixed-base robot is a single machine, the robots that reached its bay are jobs with
release times (their bay arrivals), equal non-preemptive processing times (the transfer, 55 s) and weights (the
DAPI weight p of the task's pickup point). The bound is the minimum of Σ w_k (S_k − r_k) over all
non-overlapping start times S_k ≥ r_k: the scheduling problem 1 | r_k, p_k = p | Σ w_k W_k. Any scheduler's run
is one feasible schedule of it, so its DAPI at the drop point is never below the bound. The bound is for *that
run's* arrivals, which themselves depend on the schedule (a robot served late starts its next task late), so it
is a yardstick for the ordering at the drop points, not the best DAPI any scheduler could reach.

How it is solved (docs/design.md §7):

* **Dominance.** With equal processing times, a job that arrived no later and weighs no less than another can
  always go first (swapping their slots never costs more), so only pairs (a, b) with r_a < r_b and w_a < w_b
  need an order variable. With the paper's four distinct weights most pairs are fixed.
* **Blocks.** Jobs are split where the first-come-first-served schedule leaves the machine idle. Solving blocks
  on their own is a relaxation (the blocks do not compete for the machine); if the blocks' optimal schedules do
  not overlap it is exact, otherwise the overlapping blocks are merged and solved again.
* **Exact solvers.** ``method="milp"`` solves each block as a disjunctive MILP (order variables with big-M)
  with HiGHS through ``scipy.optimize.milp`` within a time limit; if the limit stops the search, HiGHS' dual
  bound (a valid lower bound from its relaxations) is used and the result says ``exact=False``. The big-M
  relaxation is weak, so a block of 40 jobs at a busy drop point rarely closes in seconds. ``method="chains"``
  (the default) uses the dominance above: the jobs of one weight form a chain served in release order, and a
  label-setting dynamic programme over how many jobs of each chain are done, keeping the Pareto set of
  (machine free time, cost), is exact; with the paper's four weights it takes milliseconds. If its labels
  exceed a budget (many distinct weights) it hands the block to the MILP. Both are tested against brute force.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import coo_matrix

#: Default HiGHS time limit per block, seconds.
TIME_LIMIT_S = 10.0


@dataclass(frozen=True)
class DropBound:
    """The bound at one drop point: the value, whether it is the optimum, the jobs and blocks solved."""

    drop: int
    value: float
    exact: bool
    jobs: int
    blocks: int


@dataclass(frozen=True)
class RunBound:
    """The bound of a run: per drop point and in total (exact only if every drop point's is)."""

    drops: tuple[DropBound, ...]

    @property
    def value(self) -> float:
        return float(sum(d.value for d in self.drops))

    @property
    def exact(self) -> bool:
        return all(d.exact for d in self.drops)


def greedy_cost(order: Sequence[int], release: Sequence[float], weight: Sequence[float], p: float) -> float:
    """Σ w (S − r) when the jobs are served in ``order``, each as early as possible (optimal for that order)."""
    t, cost = -math.inf, 0.0
    for k in order:
        s = max(t, float(release[k]))
        cost += float(weight[k]) * (s - float(release[k]))
        t = s + p
    return cost


def _blocks(release: Sequence[float], p: float) -> list[list[int]]:
    """Jobs (sorted by release) split where the first-come-first-served schedule idles."""
    order = sorted(range(len(release)), key=lambda k: (release[k], k))
    blocks: list[list[int]] = []
    end = -math.inf
    for k in order:
        if not blocks or release[k] >= end:
            blocks.append([])
        blocks[-1].append(k)
        end = max(end, float(release[k])) + p
    return blocks


def _chains_block(jobs: Sequence[int], release: Sequence[float], weight: Sequence[float], p: float,
                  max_labels: int) -> tuple[float, float] | None:
    """Exact (value, end time) of one block by the chain DP; None if the labels exceed ``max_labels``."""
    chains: dict[float, list[int]] = {}
    for k in sorted(jobs, key=lambda k: (release[k], k)):
        chains.setdefault(float(weight[k]), []).append(k)
    chain = list(chains.values())
    m = len(chain)
    layer: dict[tuple[int, ...], list[tuple[float, float]]] = {(0,) * m: [(-math.inf, 0.0)]}
    for _ in range(len(jobs)):
        grown: dict[tuple[int, ...], list[tuple[float, float]]] = {}
        for state, labels in layer.items():
            for c in range(m):
                i = state[c]
                if i == len(chain[c]):
                    continue
                k = chain[c][i]
                r, w = float(release[k]), float(weight[k])
                nxt = grown.setdefault(state[:c] + (i + 1,) + state[c + 1:], [])
                for t, cost in labels:
                    s = t if t > r else r
                    nxt.append((s + p, cost + w * (s - r)))
        layer = {}
        total = 0
        for state, labels in grown.items():
            labels.sort()
            keep, best = [], math.inf
            for t, cost in labels:  # Pareto: later free time must buy a lower cost
                if cost < best - 1e-9:
                    keep.append((t, cost))
                    best = cost
            layer[state] = keep
            total += len(keep)
        if total > max_labels:
            return None
    (labels,) = layer.values()
    best = min(cost for _, cost in labels)
    end = min(t for t, cost in labels if cost <= best + 1e-9)
    return best, end


def _solve_block(jobs: Sequence[int], release: Sequence[float], weight: Sequence[float], p: float,
                 time_limit_s: float) -> tuple[float, bool, list[float]]:
    """Optimal (or lower-bounded) Σ w (S − r) of one block; returns (value, exact, start times in job order)."""
    n = len(jobs)
    r = np.array([float(release[k]) for k in jobs])
    w = np.array([float(weight[k]) for k in jobs])
    fcfs = sorted(range(n), key=lambda i: (r[i], i))
    if n == 1:
        return 0.0, True, [float(r[0])]
    # pairs needing an order variable: a earlier-released but lighter than b
    free = [(a, b) for a in range(n) for b in range(n) if (r[a], a) < (r[b], b) and w[a] < w[b]]
    if not free:  # dominance fixes the whole order: release order (ties by weight, heavier first)
        order = sorted(range(n), key=lambda i: (r[i], -w[i], i))
        starts, t = [0.0] * n, -math.inf
        for i in order:
            starts[i] = max(t, r[i])
            t = starts[i] + p
        return float(sum(w[i] * (starts[i] - r[i]) for i in range(n))), True, starts
    horizon = float(r.max() + n * p)
    big_m = horizon - float(r.min()) + p
    nv = n + len(free)  # S_0..S_{n-1}, then y per free pair (1: a before b)
    c = np.concatenate([w, np.zeros(len(free))])
    rows, cols, vals, lo, hi = [], [], [], [], []
    row = 0

    def add(coefs: list[tuple[int, float]], lb: float, ub: float) -> None:
        nonlocal row
        for col, v in coefs:
            rows.append(row)
            cols.append(col)
            vals.append(v)
        lo.append(lb)
        hi.append(ub)
        row += 1

    # fixed pairs: for i before j in dominance order, S_j ≥ S_i + p
    for a in range(n):
        for b in range(n):
            if (r[a], a) < (r[b], b) and w[a] >= w[b]:
                add([(b, 1.0), (a, -1.0)], p, np.inf)
    for y, (a, b) in enumerate(free):
        col = n + y
        add([(b, 1.0), (a, -1.0), (col, -big_m)], p - big_m, np.inf)  # y=1: S_b ≥ S_a + p
        add([(a, 1.0), (b, -1.0), (col, big_m)], p, np.inf)  # y=0: S_a ≥ S_b + p
    a_mat = coo_matrix((vals, (rows, cols)), shape=(row, nv)).tocsr()
    lb = np.concatenate([r, np.zeros(len(free))])
    ub = np.concatenate([np.full(n, horizon), np.ones(len(free))])
    integrality = np.concatenate([np.zeros(n), np.ones(len(free))])
    res = milp(c, integrality=integrality, bounds=Bounds(lb, ub),
               constraints=[LinearConstraint(a_mat, lo, hi)],
               options={"time_limit": float(time_limit_s), "disp": False, "mip_rel_gap": 0.0})
    offset = -float(w @ r)
    if res.status == 0 and res.x is not None:
        starts = [float(x) for x in res.x[:n]]
        return max(0.0, float(res.fun) + offset), True, starts
    dual = getattr(res, "mip_dual_bound", None)
    if dual is None or not np.isfinite(dual):
        dual = 0.0
    # no schedule proven optimal: the dual bound is valid; starts from FCFS (for the overlap check only)
    starts, t = [0.0] * n, -math.inf
    for i in fcfs:
        starts[i] = max(t, r[i])
        t = starts[i] + p
    return max(0.0, float(dual) + offset), False, starts


def _block(jobs: Sequence[int], release: Sequence[float], weight: Sequence[float], p: float, method: str,
           time_limit_s: float, max_labels: int) -> tuple[float, bool, float, float]:
    """(value, exact, first possible start, end of the schedule found) of one block."""
    first = min(float(release[k]) for k in jobs)
    if method == "chains":
        got = _chains_block(jobs, release, weight, p, max_labels)
        if got is not None:
            return got[0], True, first, got[1]
    value, exact, starts = _solve_block(jobs, release, weight, p, time_limit_s)
    return value, exact, first, max(starts) + p


#: bound methods: the chain DP (exact, MILP when its labels overflow) or the MILP alone.
METHODS = ("chains", "milp")


def drop_bound(release: Sequence[float], weight: Sequence[float], p: float, *, drop: int = 0,
               time_limit_s: float = TIME_LIMIT_S, method: str = "chains",
               max_labels: int = 200_000) -> DropBound:
    """The least Σ w (S − r) at one drop point for these bay arrivals (``release``), weights and service time."""
    if len(release) != len(weight):
        raise ValueError("release and weight must have the same length")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if not release:
        return DropBound(drop=drop, value=0.0, exact=True, jobs=0, blocks=0)
    blocks = _blocks(release, float(p))
    while True:
        solved = [_block(b, release, weight, float(p), method, time_limit_s, max_labels) for b in blocks]
        merged = False
        for i in range(len(blocks) - 1):
            if solved[i][3] > solved[i + 1][2] + 1e-9:  # the blocks' schedules overlap: solve them together
                blocks = blocks[:i] + [blocks[i] + blocks[i + 1]] + blocks[i + 2:]
                merged = True
                break
        if not merged:
            break
    value = float(sum(s[0] for s in solved))
    exact = all(s[1] for s in solved)
    return DropBound(drop=drop, value=round(value, 6), exact=exact, jobs=len(release), blocks=len(blocks))


def run_bound(records: Sequence[dict], service_time_s: float, *, time_limit_s: float = TIME_LIMIT_S,
              weight: str = "p_pickup", method: str = "chains") -> RunBound:
    """The bound of a run from its task rows (``drop``, ``drop_arrival_s``, ``p_pickup``; done tasks only).

    ``drop`` may be a 0-based int or a name like ``"D2"`` (as in tasks.csv).
    """
    by_drop: dict[int, tuple[list[float], list[float]]] = {}
    for rec in records:
        arrival = rec.get("drop_arrival_s")
        if arrival is None or (isinstance(arrival, float) and math.isnan(arrival)):
            continue
        d = rec["drop"]
        j = int(str(d)[1:]) - 1 if isinstance(d, str) else int(d)
        rel, wt = by_drop.setdefault(j, ([], []))
        rel.append(float(arrival))
        wt.append(float(rec[weight]))
    drops = tuple(drop_bound(rel, wt, service_time_s, drop=j, time_limit_s=time_limit_s, method=method)
                  for j, (rel, wt) in sorted(by_drop.items()))
    return RunBound(drops=drops)


def percent_above(value: float, bound: float) -> float:
    """How far ``value`` lies above ``bound``, in % of the bound (0 when both are 0)."""
    if bound <= 0:
        return 0.0 if value <= 0 else math.inf
    return 100.0 * (value - bound) / bound
