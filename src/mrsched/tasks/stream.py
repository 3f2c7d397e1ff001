"""The task generator: seeded Poisson arrivals with pickup and drop points drawn per docs/design.md §1.

Only this module (and the metrics) sees the true probabilities; schedulers learn demand from allocations.
"""

from __future__ import annotations

import numpy as np

from mrsched.types import Task
from mrsched.world.scenario import Scenario


def generate_tasks(sc: Scenario, n: int, rng: np.random.Generator) -> list[Task]:
    """``n`` tasks: exponential inter-arrival times (rate ``sc.arrival_rate_per_s``), P_i ~ p, D_j ~ Table I row i.

    The stream depends only on the scenario, ``n`` and ``rng`` — never on the planner or scheduler. With
    ``arrival = "closed"`` the contents are the same draws (the gaps are drawn and dropped) and every
    ``created_s`` is 0: the kernel releases such tasks as others finish and stamps the release time then.
    """
    closed = sc.arrival == "closed"
    gaps = rng.exponential(1.0 if closed else 1.0 / sc.arrival_rate_per_s, size=n)
    times = np.zeros(n) if closed else np.cumsum(gaps)
    u_pick = rng.random(n)
    u_drop = rng.random(n)
    cum_p = np.cumsum(sc.p)
    pick = np.searchsorted(cum_p, u_pick, side="right")
    if sc.shift is not None:  # from task ``after_tasks`` on, pickup points follow the shifted p
        late = np.arange(n) >= sc.shift.after_tasks
        pick[late] = np.searchsorted(np.cumsum(sc.shift.p), u_pick[late], side="right")
    pick = np.minimum(pick, len(cum_p) - 1)
    drop = np.zeros(n, dtype=np.int64)
    for i, row in enumerate(sc.drop_table):
        mine = pick == i
        cum_q = np.cumsum(row)
        drop[mine] = np.minimum(np.searchsorted(cum_q, u_drop[mine], side="right"), len(cum_q) - 1)
    return [Task(id=k, created_s=round(t, 3), pickup=i, drop=j)
            for k, (t, i, j) in enumerate(zip(times.tolist(), pick.tolist(), drop.tolist(), strict=True))]


def true_pickup_probability(sc: Scenario, task: Task) -> float:
    """The generator's probability of the task's pickup point when it was generated (for DAPI)."""
    p = sc.shift.p if (sc.shift is not None and task.id >= sc.shift.after_tasks) else sc.p
    return p[task.pickup]
