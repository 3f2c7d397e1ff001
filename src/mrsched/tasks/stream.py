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
    tasks = []
    cum_p = np.cumsum(sc.p)
    cum_shift = np.cumsum(sc.shift.p) if sc.shift is not None else None
    cum_q = [np.cumsum(row) for row in sc.drop_table]
    for k in range(n):
        cp = cum_shift if (cum_shift is not None and k >= sc.shift.after_tasks) else cum_p
        i = min(int(np.searchsorted(cp, u_pick[k], side="right")), len(cp) - 1)
        j = min(int(np.searchsorted(cum_q[i], u_drop[k], side="right")), len(cum_q[i]) - 1)
        tasks.append(Task(id=k, created_s=round(float(times[k]), 3), pickup=i, drop=j))
    return tasks


def true_pickup_probability(sc: Scenario, task: Task) -> float:
    """The generator's probability of the task's pickup point when it was generated (for DAPI)."""
    p = sc.shift.p if (sc.shift is not None and task.id >= sc.shift.after_tasks) else sc.p
    return p[task.pickup]
