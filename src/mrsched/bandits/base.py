"""The DemandEstimator interface: learn which groups Ψ the environment demands most (docs/design.md §6)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class DemandEstimator(ABC):
    """Estimates the demand for each group from the stream of allocations it observes."""

    name: str = "base"

    @abstractmethod
    def reset(self, n_groups: int, rng: np.random.Generator) -> None:
        """Forget everything; ``n_groups`` arms."""

    @abstractmethod
    def observe(self, group: int) -> None:
        """A new task was allocated to ``group``; the estimator learns from it (fully or partially)."""

    @abstractmethod
    def estimates(self) -> np.ndarray:
        """Current estimated demand per group (floats, one per group)."""

    def priority(self) -> list[int]:
        """κ: groups by estimated demand, highest first; ties by lower index."""
        est = self.estimates()
        return sorted(range(len(est)), key=lambda g: (-float(est[g]), g))
