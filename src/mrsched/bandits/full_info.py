"""The full-information demand estimator: a DARTS-bandit ablation that sees every task's group (docs/design.md §6).

Every allocation is an observation for every arm (reward 1 for the task's group, 0 for the others), so the
estimate of group i is the Beta posterior mean (c_i + α₀) / (n + α₀ + β₀) with c_i the allocations to i out of
n. It is the best a learner of the allocation stream can do: the bound the bandit's partial feedback chases.
With a discount γ all counts decay by γ before each observation (a window of ≈ 1/(1 − γ) tasks).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from mrsched.bandits.base import DemandEstimator
from mrsched.errors import InputError


class FullInformation(DemandEstimator):
    """Allocation counts per group smoothed by a Beta prior: the full-information ablation of the bandit."""

    name = "full-information"

    def __init__(
        self, *, prior: tuple[float, float] | Sequence[float] = (1.0, 1.0), discount: float | None = None
    ) -> None:
        if len(prior) != 2 or not (float(prior[0]) > 0 and float(prior[1]) > 0):
            raise InputError(f"prior must be two positive numbers (alpha, beta), got {prior!r}")
        if discount is not None and not 0.0 < float(discount) <= 1.0:
            raise InputError(f"discount must be in (0, 1] or None, got {discount!r}")
        self.prior = (float(prior[0]), float(prior[1]))
        self.discount = None if discount is None else float(discount)
        self.counts = np.zeros(0)
        self.total = 0.0

    def reset(self, n_groups: int, rng: np.random.Generator) -> None:
        """Forget all counts (``rng`` is unused: the estimator is deterministic)."""
        self.counts = np.zeros(int(n_groups), dtype=float)
        self.total = 0.0

    def observe(self, group: int) -> None:
        """Count one allocation to ``group`` (after decaying old counts if discounted)."""
        if not 0 <= group < len(self.counts):
            raise InputError(f"group must be in [0, {len(self.counts)}), got {group!r}")
        if self.discount is not None:
            self.counts *= self.discount
            self.total *= self.discount
        self.counts[group] += 1.0
        self.total += 1.0

    def estimates(self) -> np.ndarray:
        """Smoothed share of allocations per group."""
        a0, b0 = self.prior
        return (self.counts + a0) / (self.total + a0 + b0)

    def state(self) -> dict[str, Any]:
        """JSON-able view for the run record."""
        return {"estimates": [float(x) for x in self.estimates()], "counts": [float(x) for x in self.counts]}


class KnownDemand(DemandEstimator):
    """The true demand handed in from outside: the oracle's estimator (beyond the paper, docs/design.md §5)."""

    name = "known-demand"

    def __init__(self, true_p: Sequence[float]) -> None:
        p = [float(x) for x in true_p]
        if not p or any(not np.isfinite(x) or x < 0 for x in p):
            raise InputError(
                f"true_p must be non-negative finite numbers, one per group, got {list(true_p)!r}"
            )
        self.true_p = np.array(p)

    def reset(self, n_groups: int, rng: np.random.Generator) -> None:
        """Check that there is one probability per group; nothing to forget."""
        if int(n_groups) != len(self.true_p):
            raise InputError(f"true_p has {len(self.true_p)} entries but the scenario has {n_groups} groups")

    def observe(self, group: int) -> None:
        """Nothing to learn: the demand is known."""

    def estimates(self) -> np.ndarray:
        """The true probabilities."""
        return self.true_p.copy()

    def state(self) -> dict[str, Any]:
        """JSON-able view for the run record."""
        return {"estimates": [float(x) for x in self.true_p]}
