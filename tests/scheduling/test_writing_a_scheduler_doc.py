"""docs/writing-a-scheduler.md: its example runs as written, stays under 50 lines, and passes check_scheduler."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from mrsched import registry, scheduling
from mrsched.errors import InputError
from mrsched.scheduling.base import SchedulerContext, WaitingRobot

DOC = Path(__file__).resolve().parents[2] / "docs" / "writing-a-scheduler.md"


def example_code() -> str:
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) == 1, "the page should hold one Python example"
    return blocks[0]


@pytest.fixture
def clean_registry():
    yield
    registry.unregister("scheduler", "busiest")


def test_the_documented_scheduler_is_written_registered_and_checked_in_under_50_lines(clean_registry):
    code = example_code()
    assert len(code.strip().splitlines()) < 50
    ns: dict = {}
    exec(compile(code, str(DOC), "exec"), ns)  # raises if the example or its check_scheduler calls fail
    s = ns["scheduler"]
    assert s.min_count == 2 and "busiest" in scheduling.SCHEDULERS
    # It behaves as documented: the group with most robots waiting goes first.
    g = [0, 0, 1, 1, 1]
    ctx = SchedulerContext(n_groups=2, n_drops=1, robot_group=g, cycle_time_s=[1.0] * 5, backlog=[0] * 5)
    s.reset(ctx, np.random.default_rng(0))
    q = [WaitingRobot(0, 0, 1.0, 10), WaitingRobot(2, 1, 3.0, 12), WaitingRobot(3, 1, 4.0, 13)]
    assert s.choose(0, q, 5.0).robot == 2
    with pytest.raises(InputError, match="already registered"):
        ns["register_scheduler"]("busiest", ns["BusiestGroupFirst"])


def test_the_registered_example_runs_in_the_simulator(clean_registry):
    from mrsched.sim import SimConfig, run

    exec(compile(example_code(), str(DOC), "exec"), {})
    with pytest.raises(InputError, match=r"scheduler.min_count: must be a whole number >= 1, got '0'"):
        scheduling.make_scheduler("busiest:min_count=0")
    res = run(SimConfig(scheduler="busiest", scheduler_options={"min_count": 2}, tasks=15, seed=1))
    assert res.summary["tasks_done"] == 15 and res.summary["scheduler"] == "busiest"
