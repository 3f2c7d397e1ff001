"""One contract every registered scheduler honours (docs/design.md §5): a valid, deterministic, JSON-able choice."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers_sched import PAPER_P, paper_context, waiting

from mrsched.scheduling import SCHEDULERS, OverrideScheduler, make_scheduler
from mrsched.types import Task

NAMES = sorted(SCHEDULERS)


def build(name: str):
    return make_scheduler(name, true_p=PAPER_P)


def feed(s, n: int, seed: int) -> None:
    """Allocate ``n`` tasks drawn from the paper's pickup probabilities."""
    env = np.random.default_rng(seed)
    for i in range(n):
        g = int(env.choice(5, p=PAPER_P))
        s.on_task_allocated(Task(i, float(i), g, i % 3), g, float(i))


def run_choices(name: str, seed: int, wrap: bool = False) -> list[int]:
    ctx = paper_context(cycle=[90.0 + 3 * r for r in range(20)], backlog=[r % 3 for r in range(20)])
    s = build(name)
    if wrap:
        s = OverrideScheduler(s)
    s.reset(ctx, np.random.default_rng(seed))
    env = np.random.default_rng(seed + 1)
    out = []
    for step in range(60):
        g = int(env.choice(5, p=PAPER_P))
        s.on_task_allocated(Task(step, float(step), g, step % 3), g, float(step))
        robots = sorted(env.choice(20, size=int(env.integers(1, 7)), replace=False).tolist())
        q = waiting(ctx, *((r, float(env.integers(0, 5))) for r in robots))
        w = s.choose(step % 3, q, float(step))
        assert w in q
        out.append(w.robot)
    return out


@pytest.mark.parametrize("name", NAMES)
def test_choice_is_one_of_the_waiting(name):
    run_choices(name, seed=0)


@pytest.mark.parametrize("name", NAMES)
def test_single_waiting_robot_is_served(name):
    ctx = paper_context()
    s = build(name)
    s.reset(ctx, np.random.default_rng(0))
    q = waiting(ctx, (17, 3.0))
    assert s.choose(1, q, 5.0) is q[0]


@pytest.mark.parametrize("name", NAMES)
def test_identical_robots_break_ties_fcfs_then_lower_id(name):
    # Same group, same period, same backlog: only arrival and id differ.
    ctx = paper_context()
    s = build(name)
    s.reset(ctx, np.random.default_rng(0))
    feed(s, 50, seed=1)
    assert s.choose(0, waiting(ctx, (2, 9.0), (1, 4.0), (3, 6.0)), 10.0).robot == 1
    assert s.choose(0, waiting(ctx, (3, 4.0), (1, 4.0), (2, 4.0)), 10.0).robot == 1


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_choices(name):
    assert run_choices(name, seed=3) == run_choices(name, seed=3)


@pytest.mark.parametrize("name", NAMES)
def test_wrapped_in_override_without_commands_changes_nothing(name):
    assert run_choices(name, seed=4, wrap=True) == run_choices(name, seed=4)


@pytest.mark.parametrize("name", NAMES)
def test_choose_leaves_the_queue_alone_and_snapshot_is_json(name):
    ctx = paper_context()
    s = build(name)
    s.reset(ctx, np.random.default_rng(0))
    feed(s, 20, seed=2)
    q = waiting(ctx, (0, 1.0), (16, 2.0), (9, 0.5))
    before = list(q)
    s.choose(2, q, 3.0)
    assert q == before
    snap = s.snapshot()
    assert isinstance(snap, dict)
    json.dumps(snap)


@pytest.mark.parametrize("name", NAMES)
def test_reset_starts_over(name):
    ctx = paper_context()
    s = build(name)
    s.reset(ctx, np.random.default_rng(5))
    feed(s, 30, seed=6)
    first = s.snapshot()
    s.reset(ctx, np.random.default_rng(5))
    feed(s, 30, seed=6)
    assert s.snapshot() == first
