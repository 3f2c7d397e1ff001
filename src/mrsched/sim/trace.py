"""Every robot's cell over time (trace.parquet), recorded from the simulation's public view between steps.

The recorder is an observer (:mod:`mrsched.sim.observe`): when attached and after every step it reads
``Simulation.view()``, so row ``t`` holds where each robot stands at the start of second ``t`` — the cell in which
the step of second ``t`` finds it (a task's ``loaded_s = t`` means its robot is at its loading cell in row ``t``).
This is what ``mrsched plot trajectories`` draws, like the paper's Figure 6.

With an executor that keeps continuous poses (the kinematic model, docs/kinematics.md) the trace also has each
robot's pose at that instant: ``x_m``, ``y_m`` (metres, the centre of cell (0, 0) at the origin, y growing with
the row) and ``theta`` (radians, 0 = facing +x, π/2 = facing down the rows); ``x`` and ``y`` stay the cell.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from mrsched.sim.observe import Observer
from mrsched.sim.view import SimView

if TYPE_CHECKING:
    from mrsched.sim.engine import Simulation
    from mrsched.sim.metrics import RunResult

#: trace.parquet columns: second, robot id (0-based; M1 = 0), its group (0-based), cell (x, y), state, task (-1).
TRACE_COLUMNS = ("t", "robot", "group", "x", "y", "state", "task")
#: The columns a continuous-pose executor adds: metres and radians (docs/kinematics.md).
POSE_COLUMNS = ("x_m", "y_m", "theta")


class TraceRecorder(Observer):
    """Collects one row per robot per recorded view; ``frame()`` gives the trace as a DataFrame."""

    def __init__(self, width: int) -> None:
        self.width = int(width)
        self._t: list[int] = []
        self._robot: list[int] = []
        self._group: list[int] = []
        self._cell: list[int] = []
        self._state: list[int] = []
        self._task: list[int] = []
        self._pose: list[tuple[float, float, float]] = []
        self._last_t: int | None = None
        self.with_poses = False  # set when attached to a simulation whose executor keeps poses

    def attached(self, sim: Simulation) -> None:
        self.with_poses = callable(getattr(sim.executor, "poses", None))
        self.record(sim.view(), self._poses_of(sim))

    def after_step(self, sim: Simulation, more: bool) -> None:
        self.record(sim.view(), self._poses_of(sim))

    def _poses_of(self, sim: Simulation) -> list[tuple[float, float, float]] | None:
        return sim.executor.poses() if self.with_poses else None  # type: ignore[attr-defined]

    def record(self, view: SimView, poses: list[tuple[float, float, float]] | None = None) -> None:
        """Append the robots of ``view`` (a second already recorded is skipped), with their ``poses``
        (x, y, θ per robot id) when the executor keeps them."""
        if self._last_t == view.t:
            return
        self._last_t = view.t
        if poses is not None:
            self._pose.extend(poses[rv.id] for rv in view.robots)
        for rv in view.robots:
            self._t.append(view.t)
            self._robot.append(rv.id)
            self._group.append(rv.group)
            self._cell.append(rv.cell)
            self._state.append(int(rv.state))
            self._task.append(rv.task)

    def frame(self) -> pd.DataFrame:
        """The trace, cells as (x, y) = (column, row), state as its name."""
        from mrsched.sim.view import RobotState

        cell = np.asarray(self._cell, dtype=np.int64)
        names = {int(s): s.label for s in RobotState}
        poses = {}
        if self._pose:
            arr = np.asarray(self._pose, dtype=np.float64).reshape(-1, 3)
            poses = {"x_m": arr[:, 0], "y_m": arr[:, 1], "theta": arr[:, 2]}
        return pd.DataFrame({
            "t": np.asarray(self._t, dtype=np.int32),
            "robot": np.asarray(self._robot, dtype=np.int16),
            "group": np.asarray(self._group, dtype=np.int16),
            "x": (cell % self.width).astype(np.int16),
            "y": (cell // self.width).astype(np.int16),
            "state": pd.Categorical([names[s] for s in self._state], categories=list(names.values())),
            "task": np.asarray(self._task, dtype=np.int32),
            **poses,
        })


def run_traced(sim: Simulation, progress: Callable[[int, int], None] | None = None) -> tuple[RunResult, pd.DataFrame]:
    """Run ``sim`` to the end as ``Simulation.run`` does, recording the trace; returns (result, trace)."""
    rec = sim.add_observer(TraceRecorder(sim.grid.width))
    try:
        result = sim.run(progress)
    finally:
        sim.remove_observer(rec)
    return result, rec.frame()


def write_trace(out: Path, trace: pd.DataFrame) -> Path:
    """Write ``out/trace.parquet`` through a temporary file, so a failure leaves no half-written trace."""
    out = Path(out)
    fd, tmp = tempfile.mkstemp(prefix=".trace-", suffix=".parquet", dir=out)
    os.close(fd)
    try:
        trace.to_parquet(tmp, index=False)
        os.chmod(tmp, 0o644)
        os.replace(tmp, out / "trace.parquet")
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out / "trace.parquet"


def read_trace(path: Path) -> pd.DataFrame:
    """trace.parquet of a run directory (or the file itself)."""
    path = Path(path)
    return pd.read_parquet(path / "trace.parquet" if path.is_dir() else path)
