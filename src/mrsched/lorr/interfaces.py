"""The two swappable parts of a LoRR run: the scheduler (which free robot takes which open task) and the planner
(one MAPF_T action per robot per step). A native rotation PIBT would be one more ``Planner``."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from mrsched.lorr.distances import DistanceCache
from mrsched.lorr.grid import Grid
from mrsched.lorr.taskpool import TaskPool


class Planner(Protocol):
    name: str

    def plan(self, nodes: np.ndarray, headings: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """Action codes (``rules.ACTIONS``) for robots at ``nodes`` facing ``headings``; ``goals``: node or -1."""


class Assigner(Protocol):
    name: str

    def propose(self, pool: TaskPool, nodes: np.ndarray, t: int) -> np.ndarray:
        """The schedule proposal (a task id or -1 per robot) for timestep ``t``; robots at ``nodes``."""


class Context(Protocol):
    grid: Grid
    cache: DistanceCache
