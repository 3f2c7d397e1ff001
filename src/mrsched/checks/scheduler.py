"""``check_scheduler``: the Scheduler contract (docs/design.md §5) run against any implementation.

Like Gymnasium's environment checker: a user who writes a scheduler calls ``check_scheduler(MyScheduler)``
(or an instance, or a factory) and gets an ``AssertionError`` naming the first rule it breaks. The rules are
the ones every registered scheduler is tested against:

1. ``choose`` returns one of the waiting robots and leaves the list alone; a single waiting robot is served;
2. identical robots (same group, same period, same backlog) are served earliest arrival first, then lower id;
3. ``snapshot()`` is a JSON-able dict;
4. the same seed gives the same choices, and ``reset`` starts over;
5. wrapped in the human-override wrapper without commands, it chooses exactly as alone.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np

from mrsched.scheduling.base import Scheduler, SchedulerContext, WaitingRobot
from mrsched.types import Task

#: The paper warehouse's 20 robots in groups Ψ1..Ψ5 (4, 4, 3, 3, 6) and its demand, used to exercise a scheduler.
GROUP_SIZES = (4, 4, 3, 3, 6)
DEMAND = (0.30, 0.10, 0.05, 0.05, 0.50)
N_DROPS = 3


class SchedulerContractError(AssertionError):
    """A scheduler broke a rule of the contract; the message says which and how."""


def _context() -> SchedulerContext:
    robot_group = [g for g, n in enumerate(GROUP_SIZES) for _ in range(n)]
    n = len(robot_group)
    return SchedulerContext(n_groups=len(GROUP_SIZES), n_drops=N_DROPS, robot_group=robot_group,
                            cycle_time_s=[90.0 + 3 * r for r in range(n)], backlog=[r % 3 for r in range(n)])


def _uniform_context() -> SchedulerContext:
    ctx = _context()
    return SchedulerContext(n_groups=ctx.n_groups, n_drops=ctx.n_drops, robot_group=ctx.robot_group,
                            cycle_time_s=[100.0] * len(ctx.robot_group), backlog=[0] * len(ctx.robot_group))


def _waiting(ctx: SchedulerContext, pairs: list[tuple[int, float]]) -> list[WaitingRobot]:
    return [WaitingRobot(robot=r, group=ctx.robot_group[r], arrival_s=a, task=100 + r) for r, a in pairs]


def _feed(s: Scheduler, n: int, seed: int, start: int = 0) -> None:
    env = np.random.default_rng(seed)
    for i in range(start, start + n):
        g = int(env.choice(len(DEMAND), p=DEMAND))
        s.on_task_allocated(Task(i, float(i), g, i % N_DROPS), g, float(i))


def _fail(name: str, rule: str, detail: str) -> None:
    raise SchedulerContractError(f"scheduler {name!r} breaks the contract: {rule}: {detail}")


def _choices(make: Callable[[], Scheduler], seed: int, wrap: bool = False) -> list[int]:
    """60 services at random drop points, queues and allocations; the chosen robots."""
    from mrsched.scheduling.override import OverrideScheduler

    ctx = _context()
    s = make()
    name = getattr(s, "name", type(s).__name__)
    if wrap:
        s = OverrideScheduler(s)
    s.reset(ctx, np.random.default_rng(seed))
    env = np.random.default_rng(seed + 1)
    out = []
    for step in range(60):
        g = int(env.choice(len(DEMAND), p=DEMAND))
        s.on_task_allocated(Task(step, float(step), g, step % N_DROPS), g, float(step))
        robots = sorted(env.choice(len(ctx.robot_group), size=int(env.integers(1, 7)), replace=False).tolist())
        q = _waiting(ctx, [(r, float(env.integers(0, 5))) for r in robots])
        before = list(q)
        w = s.choose(step % N_DROPS, q, float(step))
        if not any(w is x for x in before) and w not in before:
            _fail(name, "choose must return one of the waiting robots", f"got {w!r} from {before!r}")
        if q != before:
            _fail(name, "choose must leave the waiting list alone", f"{before!r} became {q!r}")
        out.append(w.robot)
    return out


def _factory(obj: Any) -> Callable[[], Scheduler]:
    if isinstance(obj, Scheduler):
        return lambda: obj  # one instance: reset() must make it start over
    if callable(obj):
        return obj
    raise SchedulerContractError(f"check_scheduler needs a Scheduler, a Scheduler class or a factory, got {obj!r}")


def check_scheduler(obj: Scheduler | Callable[[], Scheduler]) -> None:
    """Run the Scheduler contract against ``obj`` (an instance, a class or a zero-argument factory).

    Raises :class:`SchedulerContractError` (an ``AssertionError``) naming the first rule broken; returns None
    if every rule holds.
    """
    make = _factory(obj)
    first = make()
    if not isinstance(first, Scheduler):
        raise SchedulerContractError(f"{first!r} is not a mrsched.scheduling.base.Scheduler (subclass it)")
    name = getattr(first, "name", type(first).__name__)

    # 1. a valid choice, the list left alone; one waiting robot is served.
    _choices(make, seed=0)
    ctx = _uniform_context()
    s = make()
    s.reset(ctx, np.random.default_rng(0))
    q = _waiting(ctx, [(17, 3.0)])
    if s.choose(1, q, 5.0) != q[0]:
        _fail(name, "a single waiting robot must be served", f"did not choose {q[0]!r}")

    # 2. ties between identical robots: earliest arrival, then lower id.
    s = make()
    s.reset(ctx, np.random.default_rng(0))
    _feed(s, 50, seed=1)
    for pairs, want in (([(2, 9.0), (1, 4.0), (3, 6.0)], 1), ([(3, 4.0), (1, 4.0), (2, 4.0)], 1)):
        got = s.choose(0, _waiting(ctx, pairs), 10.0).robot
        if got != want:
            _fail(name, "identical robots are served earliest arrival first, then lower id",
                  f"(robot, arrival) {pairs}: chose robot {got}, expected {want}")

    # 3. a JSON-able snapshot.
    snap = s.snapshot()
    if not isinstance(snap, dict):
        _fail(name, "snapshot() must return a dict", f"got {type(snap).__name__}")
    try:
        json.dumps(snap)
    except (TypeError, ValueError) as e:
        _fail(name, "snapshot() must be JSON-able", str(e))

    # 4. determinism and reset.
    a, b = _choices(make, seed=3), _choices(make, seed=3)
    if a != b:
        i = next(i for i, (x, y) in enumerate(zip(a, b, strict=True)) if x != y)
        _fail(name, "the same seed must give the same choices", f"service {i}: robot {a[i]} then robot {b[i]}")
    s = make()
    s.reset(ctx, np.random.default_rng(5))
    _feed(s, 30, seed=6)
    snap1 = s.snapshot()
    s.reset(ctx, np.random.default_rng(5))
    _feed(s, 30, seed=6)
    if s.snapshot() != snap1:
        _fail(name, "reset() must start over", "the same run after reset() gives a different snapshot")

    # 5. the override wrapper without commands changes nothing.
    if _choices(make, seed=4, wrap=True) != _choices(make, seed=4):
        _fail(name, "wrapped in OverrideScheduler without commands it must choose as alone",
              "the choices differ")
