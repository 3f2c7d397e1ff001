"""The Ray executor gives the local executor's summary on every deterministic column (small local cluster)."""

from __future__ import annotations

import pandas as pd
import pytest

from mrsched.bench import DETERMINISTIC_COLUMNS, make_grid, run_grid

ray = pytest.importorskip("ray")


def test_ray_and_local_executors_agree():
    grid = make_grid(planners="astar", schedulers="fcfs,darts", seeds="0-1", tasks=30)
    local = run_grid(grid, "local", workers=2)
    assert not ray.is_initialized()
    remote = run_grid(grid, "ray", workers=2)
    assert not ray.is_initialized()  # the executor shuts down the cluster it started
    cols = list(DETERMINISTIC_COLUMNS)
    pd.testing.assert_frame_equal(local.summary[cols], remote.summary[cols])
    pd.testing.assert_frame_equal(local.tasks, remote.tasks)
    pd.testing.assert_frame_equal(local.estimates, remote.estimates)
