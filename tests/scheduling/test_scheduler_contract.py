"""One contract every registered scheduler honours (docs/design.md §5), run through ``mrsched.checks.check_scheduler``;
and the checker itself catches each kind of broken scheduler."""

from __future__ import annotations

import functools

import pytest
from helpers_sched import PAPER_P

from mrsched.checks import SchedulerContractError, check_scheduler
from mrsched.scheduling import SCHEDULERS, make_scheduler
from mrsched.scheduling.base import Scheduler, fcfs_key
from mrsched.scheduling.fcfs import FCFSScheduler

NAMES = sorted(SCHEDULERS)


@pytest.mark.parametrize("name", NAMES)
def test_every_registered_scheduler_keeps_the_contract(name):
    check_scheduler(functools.partial(make_scheduler, name, true_p=PAPER_P))


def test_one_instance_is_checked_through_reset():
    check_scheduler(make_scheduler("darts"))


class _Outsider(FCFSScheduler):
    def choose(self, drop, waiting, t):
        w = super().choose(drop, waiting, t)
        return type(w)(robot=w.robot, group=w.group, arrival_s=w.arrival_s + 1, task=w.task)


class _LastComer(Scheduler):
    name = "last"

    def choose(self, drop, waiting, t):
        return max(waiting, key=fcfs_key)


class _Popper(FCFSScheduler):
    def choose(self, drop, waiting, t):
        w = super().choose(drop, waiting, t)
        waiting.remove(w)
        return w


class _Random(FCFSScheduler):
    def reset(self, ctx, rng):
        super().reset(ctx, rng)
        import numpy as np

        self.rng = np.random.default_rng()  # ignores the seed it is given

    def choose(self, drop, waiting, t):
        if len({w.group for w in waiting}) > 1:
            return waiting[int(self.rng.integers(len(waiting)))]
        return super().choose(drop, waiting, t)


class _Unjsonable(FCFSScheduler):
    def snapshot(self):
        return {"set": {1, 2}}


class _Forgetful(FCFSScheduler):
    def __init__(self):
        self.seen = 0

    def on_task_allocated(self, task, group, t):
        self.seen += 1

    def snapshot(self):
        return {"seen": self.seen}  # reset() never clears it


@pytest.mark.parametrize(("cls", "rule"), [
    (_Outsider, "one of the waiting robots"),
    (_LastComer, "earliest arrival first"),
    (_Popper, "leave the waiting list alone"),
    (_Random, "same seed"),
    (_Unjsonable, "JSON-able"),
    (_Forgetful, "start over"),
])
def test_the_checker_names_the_rule_a_broken_scheduler_breaks(cls, rule):
    with pytest.raises(SchedulerContractError, match=rule):
        check_scheduler(cls)


def test_the_checker_refuses_what_is_not_a_scheduler():
    with pytest.raises(AssertionError, match="not a mrsched"):
        check_scheduler(lambda: object())
