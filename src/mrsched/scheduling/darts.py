"""DARTS: the paper's Algorithm 1 (demand-aware multi-robot task scheduling) over a learned priority order κ.

Algorithm 1 at the fixed-base robot of one drop point: given κ = (ψ_a, ψ_b, ...), pop groups off the front of
κ and append, for each, the waiting robots of that group in queue order to a list λ; serve the front of λ.
So the waiting robots are served group by group in κ order, FCFS (then lower id) inside a group. The
algorithm's "if a task is being executed, return" is the simulator's job: it only asks a free fixed-base
robot. κ comes from a DemandEstimator (docs/design.md §6): by default the cooperative multi-agent Thompson bandit
with one agent per fixed-base robot, learning from every allocation (``on_task_allocated``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from mrsched.bandits.base import DemandEstimator
from mrsched.bandits.cooperative import CooperativeThompson
from mrsched.bandits.full_info import FullInformation, KnownDemand
from mrsched.errors import InputError
from mrsched.scheduling.base import Scheduler, SchedulerContext, WaitingRobot, fcfs_key
from mrsched.types import Task


def darts_order(waiting: Sequence[WaitingRobot], kappa: Sequence[int]) -> list[WaitingRobot]:
    """Algorithm 1's list λ: waiting robots group by group in κ order, FCFS then id inside a group.

    Robots of groups missing from κ (which Algorithm 1 would never serve) follow, FCFS, so that a free
    fixed-base robot is never idle while someone waits.
    """
    queue = sorted(waiting, key=fcfs_key)  # T_i in arrival order
    lam: list[WaitingRobot] = []
    for psi in kappa:  # ψ_j = κ → pop
        lam.extend(w for w in queue if w.group == psi)
    listed = set(kappa)
    lam.extend(w for w in queue if w.group not in listed)
    return lam


def _opt_float(value: Any, name: str) -> float | None:
    if value is None or (isinstance(value, str) and value.strip().lower() in ("", "none", "off")):
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None


def _prior(value: Any) -> tuple[float, float]:
    if isinstance(value, str):
        value = value.replace("(", "").replace(")", "").split(",")
    try:
        a, b = (float(x) for x in value)
    except (TypeError, ValueError):
        raise InputError(f"prior must be two numbers 'alpha,beta', got {value!r}") from None
    return a, b


def _bool(value: Any, name: str) -> bool:
    if isinstance(value, str):
        v = value.strip().lower()
        if v in ("1", "true", "yes", "on"):
            return True
        if v in ("0", "false", "no", "off"):
            return False
        raise InputError(f"{name} must be true or false, got {value!r}")
    return bool(value)


class DartsScheduler(Scheduler):
    """Algorithm 1 with κ from the cooperative multi-agent Thompson bandit (paper §III; docs/design.md §5–6).

    Options: ``agents`` (default: one per fixed-base robot, ``ctx.n_drops``), ``epsilon`` (0.1), ``prior``
    ((1, 1)), ``discount`` (None), ``shared`` (True; False makes drop point j use agent j's own κ).
    ``estimator`` replaces the bandit by any DemandEstimator (the full-information ablation, the oracle).
    """

    name = "darts"

    def __init__(
        self,
        *,
        estimator: DemandEstimator | None = None,
        agents: int | None = None,
        epsilon: float = 0.1,
        prior: tuple[float, float] | Sequence[float] | str = (1.0, 1.0),
        discount: float | None = None,
        shared: bool = True,
        history: bool = True,
    ) -> None:
        n_agents = _opt_float(agents, "agents")
        if n_agents is not None and (n_agents != int(n_agents) or n_agents < 1):
            raise InputError(f"agents must be a positive integer, got {agents!r}")
        self.agents = None if n_agents is None else int(n_agents)
        self.epsilon = _opt_float(epsilon, "epsilon")
        if self.epsilon is None:
            raise InputError("epsilon must be a number in [0, 1]")
        self.prior = _prior(prior)
        self.discount = _opt_float(discount, "discount")
        self.shared = _bool(shared, "shared")
        self.record_history = _bool(history, "history")
        self._fixed_estimator = estimator
        # built now so that bad numbers fail where the user gave them; rebuilt per run in reset()
        self.estimator: DemandEstimator = estimator or self._make_bandit(self.agents or 1)
        self.history: list[dict[str, Any]] = []

    def _make_bandit(self, agents: int) -> CooperativeThompson:
        return CooperativeThompson(
            agents,
            epsilon=self.epsilon,
            prior=self.prior,
            discount=self.discount,
            shared=self.shared,
        )

    def reset(self, ctx: SchedulerContext, rng: np.random.Generator) -> None:
        """Start a run: a fresh estimator at the prior, drawing only from ``rng``."""
        super().reset(ctx, rng)
        if self._fixed_estimator is None:
            self.estimator = self._make_bandit(self.agents or max(1, ctx.n_drops))
        self.estimator.reset(ctx.n_groups, rng)
        self.history = []

    def on_task_allocated(self, task: Task, group: int, t: float) -> None:
        """The environment's feedback: the estimator learns that ``task`` needed ``group``."""
        self.estimator.observe(group)
        if self.record_history:
            est = [float(x) for x in self.estimator.estimates()]
            self.history.append({"t": float(t), "task": task.id, "group": int(group), "estimates": est})

    def kappa(self, drop: int) -> list[int]:
        """κ used at ``drop``: the common order, or agent ``drop``'s own order when agents do not share."""
        est = self.estimator
        if isinstance(est, CooperativeThompson) and not est.shared:
            return est.priority(agent=drop)
        return est.priority()

    def choose(self, drop: int, waiting: Sequence[WaitingRobot], t: float) -> WaitingRobot:
        """The front of Algorithm 1's λ for this drop point's κ."""
        return darts_order(waiting, self.kappa(drop))[0]

    def snapshot(self) -> dict[str, Any]:
        """κ, the demand estimates and the estimator's own state (pulls, last choices), JSON-able."""
        est = self.estimator
        out: dict[str, Any] = {"estimator": est.name}
        state = getattr(est, "state", None)
        out.update(state() if callable(state) else {"estimates": [float(x) for x in est.estimates()]})
        out["kappa"] = [int(g) for g in est.priority()]
        if isinstance(est, CooperativeThompson) and not est.shared:
            out["kappa_by_drop"] = [self.kappa(j) for j in range(self.ctx.n_drops)]
        return out


class DartsFullScheduler(DartsScheduler):
    """Algorithm 1 with the full-information estimator: the ablation seeing every task's group (docs/design.md §6)."""

    name = "darts-full"

    def __init__(
        self,
        *,
        prior: tuple[float, float] | Sequence[float] | str = (1.0, 1.0),
        discount: float | None = None,
        history: bool = True,
    ) -> None:
        p, d = _prior(prior), _opt_float(discount, "discount")
        super().__init__(estimator=FullInformation(prior=p, discount=d), prior=p, history=history)


class OracleScheduler(DartsScheduler):
    """Algorithm 1 with κ from the true probabilities: the bound the bandit chases (docs/design.md §5)."""

    name = "oracle"

    def __init__(self, true_p: Sequence[float], *, history: bool = False) -> None:
        if true_p is None:
            raise InputError("the oracle scheduler needs the true pickup probabilities (true_p)")
        super().__init__(estimator=KnownDemand(true_p), history=history)

    def on_demand_shift(self, true_p: Sequence[float]) -> None:
        """The generator's demand changed (a non-stationary scenario): the oracle knows at once."""
        self.estimator = KnownDemand(true_p)
