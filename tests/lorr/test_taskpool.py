"""LoRR 2024 task rules: errands in order, a task counts at its last errand, the pool refilled, proposals
refused as the start kit refuses them."""

from __future__ import annotations

import numpy as np
from lorr_problems import write_problem

from mrsched.lorr.problem import read_problem
from mrsched.lorr.taskpool import TaskPool


def pool_of(tmp_path, tasks, starts=(0, 1), reveal=1.0) -> TaskPool:
    p = read_problem(write_problem(tmp_path, ["....", "....", "...."], list(starts), tasks, reveal=reveal))
    pool = TaskPool(p)
    pool.reveal(0)
    return pool


def test_reveal_keeps_int_reveal_times_team_open_and_refills(tmp_path) -> None:
    pool = pool_of(tmp_path, [[5], [6], [7], [8]], starts=(0, 1, 2), reveal=1.5)
    assert sorted(pool.open) == [0, 1, 2, 3]  # int(1.5 * 3) = 4
    pool.update(np.array([0, -1, -1]), np.array([5, 1, 2]), 1)  # robot 0 is on task 0's only errand
    assert pool.finished == 1 and sorted(pool.open) == [1, 2, 3, 4]
    assert pool.open[4].errands == (5,) and pool.open[4].revealed == 1  # task 4 is line 0 again


def test_errands_count_in_order_and_the_task_at_its_last(tmp_path) -> None:
    pool = pool_of(tmp_path, [[5, 6, 7], [9]])
    plan = np.array([0, -1])
    pool.update(plan, np.array([6, 1]), 1)  # second errand first: nothing
    assert pool.events == [] and pool.open[0].next_errand == 0
    pool.update(plan, np.array([5, 1]), 2)
    pool.update(plan, np.array([6, 1]), 3)
    assert pool.finished == 0 and pool.open[0].next_errand == 2
    freed = pool.update(plan, np.array([7, 1]), 4)
    assert freed == [0] and pool.finished == 1 and 0 not in pool.open
    assert pool.events == [(2, 0, 0, 1), (3, 0, 0, 2), (4, 0, 0, 3)]
    assert pool.assignment.tolist() == [-1, -1]
    assert pool.actual_schedule[0] == [(1, 0)]  # the schedule records proposals, not finishes
    pool.update(np.array([-1, -1]), np.array([7, 1]), 5)
    assert pool.actual_schedule[0] == [(1, 0), (5, -1)]


def test_refused_proposals_change_nothing(tmp_path) -> None:
    pool = pool_of(tmp_path, [[5, 6], [9], [10]], reveal=1.5)
    pool.update(np.array([0, -1]), np.array([5, 1]), 1)  # robot 0 opens task 0
    assert pool.refusal(np.array([1, -1]))[3] == "task is already opened by the second agent"
    assert pool.refusal(np.array([0, 0]))[3] == "task is already assigned by the second agent at the same time"
    assert pool.refusal(np.array([0, 77]))[3] == "task already finished"
    before = pool.assignment.copy()
    assert not pool.propose(np.array([1, -1]), 2)
    assert pool.assignment.tolist() == before.tolist()
    assert pool.schedule_errors[-1][4] == "task is already opened by the second agent"
    assert pool.propose(np.array([0, 1]), 2)  # an unopened task can be given, and taken back
    assert pool.propose(np.array([0, 2]), 3)
    assert pool.actual_schedule[1] == [(1, -1), (2, 1), (3, 2)]
