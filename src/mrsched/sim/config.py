"""What a simulation run is made of: scenario, planner, scheduler, number of tasks, seed."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mrsched.errors import InputError
from mrsched.world.scenario import Scenario


@dataclass
class SimConfig:
    """One run. ``scenario`` is a built-in name, a ``.toml`` path or a ``Scenario``."""

    scenario: str | Scenario = "paper"
    planner: str = "astar"
    scheduler: str = "fcfs"
    tasks: int = 200
    seed: int = 0
    planner_options: dict[str, Any] = field(default_factory=dict)
    scheduler_options: dict[str, Any] = field(default_factory=dict)
    allocator: str = "auction"  # docs/design.md §4: "auction" or "demand"
    executor: str | None = None  # how robots follow their plans (sim/executor.py); None: the scenario's
    # [execution] model, "grid" unless it names another
    max_time_s: int | None = None  # safety bound; default: generous multiple of the last arrival

    def check(self) -> None:
        """Raise ``InputError`` for values no run could use (naming the field; the CLI maps it to its flag)."""
        if not isinstance(self.tasks, int) or self.tasks < 1:
            raise InputError(f"must be a positive integer, got {self.tasks!r}", where="tasks")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"must be a non-negative integer, got {self.seed!r}", where="seed")

    @property
    def scenario_name(self) -> str:
        return self.scenario if isinstance(self.scenario, str) else self.scenario.name


def run_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator, np.random.Generator]:
    """Independent generators for (task stream, scheduler, simulator) derived from one seed.

    The task stream's generator depends on the seed alone, so every planner and scheduler sees the same tasks.
    """
    tasks_ss, sched_ss, sim_ss = np.random.SeedSequence(seed).spawn(3)
    return np.random.default_rng(tasks_ss), np.random.default_rng(sched_ss), np.random.default_rng(sim_ss)


def extra_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The imperfect world's generators (execution model, faults): children 4 and 5 of the seed, after the three
    of :func:`run_streams`, which ``spawn`` keeps identical, so adding them changes no existing run."""
    exec_ss, fault_ss = np.random.SeedSequence(seed).spawn(5)[3:]
    return np.random.default_rng(exec_ss), np.random.default_rng(fault_ss)
