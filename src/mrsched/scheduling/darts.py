"""DARTS: the paper's Algorithm 1 (demand-aware multi-robot task scheduling) over a learned priority order κ.

Algorithm 1 at the fixed-base robot of one drop point: given κ = (ψ_a, ψ_b, ...), pop groups off the front of
κ and append, for each, the waiting robots of that group in queue order to a list λ; serve the front of λ.
So the waiting robots are served group by group in κ order, FCFS (then lower id) inside a group. The
algorithm's "if a task is being executed, return" is the simulator's job: it only asks a free fixed-base
robot. κ comes from a DemandEstimator (docs/design.md §6): by default the cooperative multi-agent Thompson bandit
with one agent per fixed-base robot, learning from every allocation (``on_task_allocated``).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mrsched.bandits.base import DemandEstimator
from mrsched.bandits.cooperative import CooperativeThompson
from mrsched.bandits.full_info import FullInformation, KnownDemand
from mrsched.errors import InputError
from mrsched.registry import BadOption, Options, configure, option
from mrsched.scheduling.base import Scheduler, SchedulerContext, WaitingRobot, fcfs_key
from mrsched.types import Task

#: darts:scope values: one posterior for the warehouse (today) or one per fixed-base robot.
SCOPES = ("global", "drop")

_PRIOR = "Beta(alpha, beta) prior of every group's pickup probability, as alpha,beta"
_DISCOUNT = "forgetting factor of the posterior per observation (none: no forgetting)"
_HISTORY = "record the estimates after every allocation (the run's history)"
_SCOPE = "global: one posterior fed by every allocation; drop: one per fixed-base robot, fed by its own tasks"
_LOOKAHEAD = "seconds ahead a drop point may idle for a higher-priority robot on its way (0: bay only)"


@dataclass(frozen=True)
class DartsFullOptions(Options):
    """Options of ``darts-full`` (the full-information ablation)."""

    prior: tuple[float, float] = option((1.0, 1.0), _PRIOR, gt=0)
    discount: float | None = option(None, _DISCOUNT, gt=0, le=1)
    history: bool = option(True, _HISTORY)
    scope: str = option("global", _SCOPE, choices=SCOPES)
    lookahead: float = option(0.0, _LOOKAHEAD, ge=0)


@dataclass(frozen=True)
class DartsOptions(DartsFullOptions):
    """Options of ``darts``: the cooperative Thompson bandit's, and Algorithm 1's."""

    agents: int | None = option(None, "bandit agents (none: one per fixed-base robot)", ge=1)
    epsilon: float = option(0.1, "chance an agent shares its draw with the others (cooperation)", ge=0, le=1)
    shared: bool = option(True, "agents share one κ (false: drop point j follows agent j's own)")

    def check(self) -> None:
        if self.scope == "drop" and (self.agents is not None or not self.shared):
            raise BadOption("scope", "scope=drop gives each fixed-base robot one agent of its own; it does not "
                            "combine with agents or shared")


@dataclass(frozen=True)
class OracleOptions(Options):
    """Options of ``oracle``."""

    history: bool = option(False, _HISTORY)
    lookahead: float = option(0.0, _LOOKAHEAD, ge=0)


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


def lookahead_order(
    waiting: Sequence[WaitingRobot], coming: Sequence[WaitingRobot], kappa: Sequence[int]
) -> list[WaitingRobot]:
    """Algorithm 1's λ over the robots in the bay and those on their way (``arrival_s`` = expected arrival).

    Within a group the robots in the bay come first (they arrived before anyone still driving), then the
    incoming ones by expected arrival; so an incoming robot heads λ only if its group ranks above every
    waiting robot's group in κ.
    """
    queue = sorted(waiting, key=fcfs_key) + sorted(coming, key=fcfs_key)
    lam: list[WaitingRobot] = []
    for psi in kappa:
        lam.extend(w for w in queue if w.group == psi)
    listed = set(kappa)
    lam.extend(w for w in queue if w.group not in listed)
    return lam


def _order(est: Sequence[float]) -> list[int]:
    """Groups by estimate, highest first, ties to the lower index (the rule of ``DemandEstimator.priority``)."""
    return sorted(range(len(est)), key=lambda g: (-float(est[g]), g))


class DartsScheduler(Scheduler):
    """Algorithm 1 with κ from the cooperative multi-agent Thompson bandit (paper §III; docs/design.md §5–6).

    Options: ``agents`` (default: one per fixed-base robot, ``ctx.n_drops``), ``epsilon`` (0.1), ``prior``
    ((1, 1)), ``discount`` (None), ``shared`` (True; False makes drop point j use agent j's own κ).
    ``scope``: ``global`` (one posterior fed by every allocation, today's reading) or ``drop`` (the paper's
    "a priority order κ_i" at each fixed-base robot r_i: drop point j's agent learns only from the tasks
    allocated to D_j and keeps its own κ_j). ``lookahead`` S seconds (0: order only the robots in the bay):
    Algorithm 1 over "the tasks allocated to" the drop point, idling for a higher-priority robot that holds a
    bay cell and is expected within S seconds (docs/design.md §5, "Our reading").
    ``estimator`` replaces the bandit by any DemandEstimator (the full-information ablation, the oracle).
    """

    name = "darts"

    def __init__(self, options: DartsOptions | None = None, *, estimator: DemandEstimator | None = None,
                 **changes: Any) -> None:
        self.options = opts = configure(DartsOptions, options, changes)
        self.agents = opts.agents
        self.epsilon = opts.epsilon
        self.prior = opts.prior
        self.discount = opts.discount
        self.shared = opts.shared
        self.record_history = opts.history
        self.scope = opts.scope
        self.lookahead = float(opts.lookahead)
        self._fixed_estimator = estimator
        # built now so that bad numbers fail where the user gave them; rebuilt per run in reset()
        self.estimator: DemandEstimator = estimator or self._make_bandit(self.agents or 1)
        self.drop_estimators: list[DemandEstimator] = []
        self.history: list[dict[str, Any]] = []
        self._idle_since: dict[tuple[int, int], float] = {}  # (drop, task) → when the drop point began to idle for it

    def _make_bandit(self, agents: int) -> DemandEstimator:
        return CooperativeThompson(
            agents,
            epsilon=self.epsilon,
            prior=self.prior,
            discount=self.discount,
            shared=self.shared,
        )

    def _make_drop_estimator(self) -> DemandEstimator:
        """One fixed-base robot's own estimator (scope=drop): a single agent, or a copy of the given estimator."""
        if self._fixed_estimator is not None:
            return copy.deepcopy(self._fixed_estimator)
        return self._make_bandit(1)

    def reset(self, ctx: SchedulerContext, rng: np.random.Generator) -> None:
        """Start a run: a fresh estimator at the prior (one per drop point with scope=drop), drawing from ``rng``."""
        super().reset(ctx, rng)
        if self._fixed_estimator is None:
            self.estimator = self._make_bandit(self.agents or max(1, ctx.n_drops))
        if self.scope == "drop":
            self.drop_estimators = [self._make_drop_estimator() for _ in range(ctx.n_drops)]
            for est in self.drop_estimators:
                est.reset(ctx.n_groups, rng)
        else:
            self.drop_estimators = []
            self.estimator.reset(ctx.n_groups, rng)
        self.history = []
        self._idle_since = {}

    def _estimates(self) -> list[float]:
        """The posterior means shown as "the" estimates: the common ones, or the drop agents' average."""
        if self.drop_estimators:
            return [float(x) for x in np.mean([e.estimates() for e in self.drop_estimators], axis=0)]
        return [float(x) for x in self.estimator.estimates()]

    def on_task_allocated(self, task: Task, group: int, t: float) -> None:
        """The environment's feedback: the estimator (of the task's drop point, scope=drop) learns ``group``."""
        if self.drop_estimators:
            self.drop_estimators[task.drop % len(self.drop_estimators)].observe(group)
        else:
            self.estimator.observe(group)
        if self.record_history:
            self.history.append({"t": float(t), "task": task.id, "group": int(group), "estimates": self._estimates()})

    def kappa(self, drop: int) -> list[int]:
        """κ used at ``drop``: the common order, or the drop point's own (scope=drop, or unshared agents)."""
        if self.drop_estimators:
            return self.drop_estimators[drop % len(self.drop_estimators)].priority()
        est = self.estimator
        if isinstance(est, CooperativeThompson) and not est.shared:
            return est.priority(agent=drop)
        return est.priority()

    def choose(self, drop: int, waiting: Sequence[WaitingRobot], t: float) -> WaitingRobot | None:
        """The front of Algorithm 1's λ for this drop point's κ; ``None`` (idle) when lookahead waits for a robot."""
        kappa = self.kappa(drop)
        if self.lookahead > 0 and self.ctx.incoming is not None:
            coming = [w for w in self.ctx.incoming(drop) if w.arrival_s <= t + self.lookahead]
            # a robot is waited for at most ``lookahead`` seconds in all, so a late robot never stalls the queue
            coming = [w for w in coming if t - self._idle_since.get((drop, w.task), t) < self.lookahead]
            if coming:
                first = lookahead_order(waiting, coming, kappa)[0]
                if first not in waiting:
                    self._idle_since.setdefault((drop, first.task), t)
                    return None
        return darts_order(waiting, kappa)[0]

    def snapshot(self) -> dict[str, Any]:
        """κ, the posterior means per group (not normalised: they need not sum to 1) and the estimator's state."""
        est = self.estimator
        out: dict[str, Any] = {"estimator": est.name}
        if self.drop_estimators:
            out["estimates"] = self._estimates()
            out["estimates_by_drop"] = [[float(x) for x in e.estimates()] for e in self.drop_estimators]
            out["kappa"] = _order(out["estimates"])
            out["kappa_by_drop"] = [self.kappa(j) for j in range(len(self.drop_estimators))]
            return out
        state = getattr(est, "state", None)
        out.update(state() if callable(state) else {"estimates": [float(x) for x in est.estimates()]})
        out["kappa"] = [int(g) for g in est.priority()]
        if isinstance(est, CooperativeThompson) and not est.shared:
            out["kappa_by_drop"] = [self.kappa(j) for j in range(self.ctx.n_drops)]
        return out


class DartsFullScheduler(DartsScheduler):
    """Algorithm 1 with the full-information estimator: the ablation seeing every task's group (docs/design.md §6)."""

    name = "darts-full"

    def __init__(self, options: DartsFullOptions | None = None, **changes: Any) -> None:
        o = configure(DartsFullOptions, options, changes)
        super().__init__(DartsOptions(prior=o.prior, discount=o.discount, history=o.history, scope=o.scope,
                                      lookahead=o.lookahead),
                         estimator=FullInformation(prior=o.prior, discount=o.discount))
        self.options = o


class OracleScheduler(DartsScheduler):
    """Algorithm 1 with κ from the true probabilities: the bound the bandit chases (docs/design.md §5)."""

    name = "oracle"

    def __init__(self, true_p: Sequence[float], options: OracleOptions | None = None, **changes: Any) -> None:
        if true_p is None:
            raise InputError("the oracle scheduler needs the true pickup probabilities (true_p)")
        o = configure(OracleOptions, options, changes)
        super().__init__(DartsOptions(history=o.history, lookahead=o.lookahead), estimator=KnownDemand(true_p))
        self.options = o

    def on_demand_shift(self, true_p: Sequence[float]) -> None:
        """The generator's demand changed (a non-stationary scenario): the oracle knows at once."""
        self.estimator = KnownDemand(true_p)
