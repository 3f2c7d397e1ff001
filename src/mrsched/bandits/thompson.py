"""ε-mixed Thompson sampling over Beta posteriors: DARTS's per-agent bandit solver (paper §III-A, docs/design.md §6).

The paper combines ε-greedy with Thompson sampling: with probability ε an agent explores a uniformly random
arm, otherwise it pulls the arm whose Beta(α, β) posterior sample is highest. Rewards lie in [0, 1]; a
fractional reward r updates α += r, β += 1 − r.

Discount (beyond the paper, for non-stationary demand): with γ in (0, 1], every update of an arm first decays
that arm's (α, β) toward the prior, α ← α₀ + γ(α − α₀), then adds the reward. The arm's posterior thus weighs
its last ≈ 1/(1 − γ) pulls. Only the pulled arm decays, so the mean of a rarely pulled arm keeps its last
estimate instead of drifting back to the prior mean — DARTS ranks every arm by its mean, so drifting would
promote rarely seen groups.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mrsched.errors import InputError


class BetaThompson:
    """One bandit agent: ε-mixed Thompson sampling with Beta posteriors, optionally discounted (paper §III-A).

    All randomness comes from ``rng``; the same generator state gives the same choices. Pass ``rng``
    explicitly wherever determinism matters (``None`` makes a fresh, unseeded generator).
    """

    def __init__(
        self,
        n_arms: int,
        epsilon: float = 0.1,
        prior: tuple[float, float] | Sequence[float] = (1.0, 1.0),
        discount: float | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        if int(n_arms) != n_arms or n_arms < 1:
            raise InputError(f"n_arms must be a positive integer, got {n_arms!r}")
        if not 0.0 <= float(epsilon) <= 1.0:
            raise InputError(f"epsilon must be in [0, 1], got {epsilon!r}")
        if len(prior) != 2 or not (float(prior[0]) > 0 and float(prior[1]) > 0):
            raise InputError(f"prior must be two positive numbers (alpha, beta), got {prior!r}")
        if discount is not None and not 0.0 < float(discount) <= 1.0:
            raise InputError(f"discount must be in (0, 1] or None, got {discount!r}")
        self.n_arms = int(n_arms)
        self.epsilon = float(epsilon)
        self.prior = (float(prior[0]), float(prior[1]))
        self.discount = None if discount is None else float(discount)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.reset()

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Return every arm to the prior (and adopt ``rng`` if given), forgetting all updates."""
        if rng is not None:
            self.rng = rng
        self.alpha = np.full(self.n_arms, self.prior[0], dtype=float)
        self.beta = np.full(self.n_arms, self.prior[1], dtype=float)
        self.pulls = np.zeros(self.n_arms, dtype=int)

    def sample(self) -> np.ndarray:
        """One Thompson draw per arm from its Beta(α, β) posterior."""
        return self.rng.beta(self.alpha, self.beta)

    def select(self) -> int:
        """Choose an arm: uniformly at random with probability ε, else the highest Thompson draw."""
        if self.rng.random() < self.epsilon:
            return int(self.rng.integers(self.n_arms))
        return int(np.argmax(self.sample()))  # ties (measure zero) go to the lower index

    def update(self, arm: int, reward: float) -> None:
        """Learn from ``reward`` in [0, 1] for pulling ``arm`` (decaying that arm first if discounted)."""
        if int(arm) != arm or not 0 <= arm < self.n_arms:
            raise InputError(f"arm must be an integer in [0, {self.n_arms}), got {arm!r}")
        r = float(reward)
        if not 0.0 <= r <= 1.0:
            raise InputError(f"reward must be in [0, 1], got {reward!r}")
        a = int(arm)
        if self.discount is not None:
            g = self.discount
            self.alpha[a] = self.prior[0] + g * (self.alpha[a] - self.prior[0])
            self.beta[a] = self.prior[1] + g * (self.beta[a] - self.prior[1])
        self.alpha[a] += r
        self.beta[a] += 1.0 - r
        self.pulls[a] += 1

    def means(self) -> np.ndarray:
        """Posterior mean α / (α + β) of every arm: the estimated expected reward."""
        return self.alpha / (self.alpha + self.beta)
