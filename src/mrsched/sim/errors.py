"""The simulator's own error."""

from __future__ import annotations


class SimulationError(RuntimeError):
    """An invariant broke (shared cell, swap, jump, a task never done): the simulator stops at once."""
