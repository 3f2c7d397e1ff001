"""Pace a simulation to the wall clock: ``speed`` simulated seconds per wall second, pausable, speed adjustable.

The runner knows nothing of servers or threads: its owner calls :meth:`RealtimeRunner.advance` as often as it
likes (a console's run thread, a test with a fake clock) and the runner lets the simulation's own loop
(``Simulation.advance``) take as many steps as the wall clock owes it: it paces, it never steps itself.
Falling behind by more than ``max_debt_s`` wall seconds drops the debt (the simulation
cannot keep up) and reports it as ``lag_s``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol


class Steppable(Protocol):
    """Anything with ``advance(steps, stop) -> steps taken`` and ``finished``: a :class:`~mrsched.sim.Simulation`."""

    @property
    def finished(self) -> bool: ...

    def advance(self, steps: int | None = None, stop: Callable[[], bool] | None = None) -> int: ...


class RealtimeRunner:
    """Steps ``sim`` in wall-clock time at ``speed``; :meth:`pause`, :meth:`resume`, :meth:`set_speed`."""

    def __init__(self, sim: Steppable, speed: float = 1.0, *, paused: bool = False,
                 clock: Callable[[], float] = time.monotonic, max_debt_s: float = 0.1) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be positive, got {speed!r}")
        self.sim = sim
        self.clock = clock
        self.max_debt_s = max_debt_s
        self._speed = float(speed)
        self._paused = paused
        self._last = clock()
        self.budget = 0.0  # simulated seconds owed, in [0, ...)
        self.lag_s = 0.0  # simulated seconds the run fell behind at the last advance
        self.running_wall_s = 0.0  # wall time spent not paused
        self.finished = False

    @property
    def speed(self) -> float:
        return self._speed

    @property
    def paused(self) -> bool:
        return self._paused

    def set_speed(self, speed: float) -> None:
        """Change the pace; what is already owed is kept."""
        if not speed > 0:
            raise ValueError(f"speed must be positive, got {speed!r}")
        self._catch_up()
        self._speed = float(speed)

    def pause(self) -> None:
        """Stop stepping; the paused wall time is never owed."""
        self._catch_up()
        self._paused = True
        self.budget = 0.0

    def resume(self) -> None:
        """Start stepping again from now."""
        self._last = self.clock()
        self._paused = False

    def _catch_up(self) -> None:
        now = self.clock()
        if not self._paused:
            self.running_wall_s += now - self._last
            self.budget += (now - self._last) * self._speed
        self._last = now

    def advance(self, max_wall_s: float = float("inf")) -> int:
        """Step the simulation as often as the wall clock owes it, for at most ``max_wall_s`` wall seconds.

        Returns the number of steps taken. Once the simulation has finished, ``finished`` is set.
        """
        if self._paused or self.finished:
            self._last = self.clock()
            return 0
        self._catch_up()
        start = self.clock()
        owed = int(self.budget)
        steps = self.sim.advance(owed, stop=lambda: self.clock() - start > max_wall_s) if owed else 0
        self.budget -= steps
        if steps < owed and self.sim.finished:
            self.finished = True
            self.budget = 0.0
        cap = max(1.0, self._speed * self.max_debt_s)
        self.lag_s = max(0.0, self.budget - 1.0)
        self.budget = min(self.budget, cap)
        return steps

    def fraction(self) -> float:
        """How far into the next simulated second the wall clock is (for smooth display), in [0, 1)."""
        return 0.0 if self.finished or self._paused else min(self.budget, 0.999)

    def wait_s(self) -> float:
        """Wall seconds until the next step is owed (0 if one is owed now; inf while paused or finished)."""
        if self._paused or self.finished:
            return float("inf")
        return max(0.0, (1.0 - self.budget) / self._speed)
