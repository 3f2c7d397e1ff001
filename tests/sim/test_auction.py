"""The sequential single-item auction (docs/design.md §4)."""

from __future__ import annotations

import pytest

from mrsched.errors import InputError
from mrsched.tasks.allocation import Bidder, SequentialAuction
from mrsched.types import Task


def _auction(dist):
    return SequentialAuction(lambda robot, cell, pickup, drop: (dist[robot], 10), load_time_s=5, service_time_s=55)


def test_lowest_estimated_completion_wins():
    a = _auction({0: 20, 1: 5, 2: 5})
    task = Task(0, 0.0, 0, 0)
    bidders = [Bidder(0, 0, 0.0, 0, 0), Bidder(1, 0, 100.0, 0, 1), Bidder(2, 0, 30.0, 0, 1)]
    # bids: 0 -> 20+5+10+55 = 90; 1 -> 100+5+5+10+55 = 175; 2 -> 30+5+70 = 105
    assert a.allocate(task, bidders, 0.0) == (0, 90.0)


def test_ties_go_to_lower_load_then_lower_id():
    a = _auction({0: 5, 1: 5, 2: 5})
    task = Task(0, 0.0, 0, 0)
    assert a.allocate(task, [Bidder(0, 0, 0.0, 0, 2), Bidder(1, 0, 0.0, 0, 1), Bidder(2, 0, 0.0, 0, 1)], 0.0)[0] == 1
    assert a.allocate(task, [Bidder(2, 0, 0.0, 0, 0), Bidder(1, 0, 0.0, 0, 0)], 0.0)[0] == 1


def test_no_bidder_is_an_error():
    with pytest.raises(InputError):
        _auction({}).allocate(Task(0, 0.0, 0, 0), [], 0.0)
