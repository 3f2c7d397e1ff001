"""The cooperative multi-agent bandit estimating demand for DARTS (paper §III-A; docs/design.md §6).

Arms are the groups Ψ1..Ψk. For every new task each agent (one per fixed-base robot) pulls an arm with
ε-mixed Thompson sampling; its reward is 1 if the task was allocated to the group it chose, else 0. The agents
broadcast (choice, reward) and, with ``shared=True`` (the paper's cooperation, after Sandula et al.), every
agent updates with all of them, so they hold one common posterior. With ``shared=False`` each agent learns
only from its own pulls (an ablation: agents do not talk) and κ is agent-specific.

A round is simultaneous: all agents choose from the posterior as it was before the task, then all updates are
applied in agent order. Since the reward of arm i is Bernoulli(p_i), the posterior mean of arm i estimates the
probability that a task needs group Ψi: the demand DARTS orders by.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from mrsched.bandits.base import DemandEstimator
from mrsched.bandits.thompson import BetaThompson
from mrsched.errors import InputError


class CooperativeThompson(DemandEstimator):
    """Several ε-mixed Thompson agents sharing choices and rewards (paper §III-A), as a DemandEstimator."""

    name = "cooperative-thompson"

    def __init__(
        self,
        agents: int = 3,
        *,
        epsilon: float = 0.1,
        prior: tuple[float, float] | Sequence[float] = (1.0, 1.0),
        discount: float | None = None,
        shared: bool = True,
    ) -> None:
        if int(agents) != agents or agents < 1:
            raise InputError(f"agents must be a positive integer, got {agents!r}")
        self.n_agents = int(agents)
        self.epsilon = float(epsilon)
        self.prior = tuple(prior)
        self.discount = discount
        self.shared = bool(shared)
        # validate the numbers now, not at the first reset
        BetaThompson(
            1, epsilon=self.epsilon, prior=self.prior, discount=discount, rng=np.random.default_rng(0)
        )
        self._solvers: list[BetaThompson] = []
        self.last_choices: list[int] = []
        self.last_rewards: list[float] = []
        self.rounds = 0

    def reset(self, n_groups: int, rng: np.random.Generator) -> None:
        """Forget everything; every agent starts at the prior and draws only from ``rng``."""
        n_solvers = 1 if self.shared else self.n_agents
        self._solvers = [
            BetaThompson(n_groups, epsilon=self.epsilon, prior=self.prior, discount=self.discount, rng=rng)
            for _ in range(n_solvers)
        ]
        self.n_groups = int(n_groups)
        self.last_choices = []
        self.last_rewards = []
        self.rounds = 0

    def posterior(self, agent: int) -> BetaThompson:
        """The Beta-Thompson posterior ``agent`` samples from: the one common posterior when shared."""
        if not self._solvers:
            raise RuntimeError("CooperativeThompson used before reset()")
        return self._solvers[0] if self.shared else self._solvers[agent % self.n_agents]

    def observe(self, group: int) -> None:
        """One round: each agent picks a group, earns 1 if the task went to it; the pairs are broadcast."""
        choices = [self.posterior(a).select() for a in range(self.n_agents)]
        rewards = [1.0 if c == group else 0.0 for c in choices]
        for a, (c, r) in enumerate(zip(choices, rewards, strict=True)):
            self.posterior(a).update(c, r)  # shared: one posterior receives every broadcast pair
        self.last_choices = choices
        self.last_rewards = rewards
        self.rounds += 1

    def estimates(self, agent: int | None = None) -> np.ndarray:
        """Posterior means per group: the common ones, or ``agent``'s (unshared; ``None`` averages agents)."""
        if self.shared or agent is not None:
            return self.posterior(agent or 0).means()
        return np.mean([s.means() for s in self._solvers], axis=0)

    def priority(self, agent: int | None = None) -> list[int]:
        """κ (of ``agent`` when unshared): groups by posterior mean, highest first, ties by lower index."""
        est = self.estimates(agent)
        return sorted(range(len(est)), key=lambda g: (-float(est[g]), g))

    def state(self) -> dict[str, Any]:
        """JSON-able view for the run record: estimates, pulls and the last round's choices and rewards."""
        out: dict[str, Any] = {
            "estimates": [float(x) for x in self.estimates()],
            "pulls": [int(x) for x in sum(s.pulls for s in self._solvers)],
            "rounds": self.rounds,
            "last_choices": list(self.last_choices),
            "last_rewards": list(self.last_rewards),
        }
        if not self.shared:
            out["estimates_by_agent"] = [[float(x) for x in s.means()] for s in self._solvers]
        return out
