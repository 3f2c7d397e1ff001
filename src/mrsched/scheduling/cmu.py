"""The cμ rule: serve the waiting robot whose task type has the largest c·μ (Kakalik & Little 1971; docs/schedulers.md).

For one non-preemptive server with per-class waiting costs c_i and service rates μ_i, serving the class with the
largest c_i·μ_i minimises the expected weighted waiting among non-idling policies. With DAPI's weights the cost
of a task from pickup point P_i is its probability p_i, and μ_i = 1 / (mean transfer time of a Ψi load).

Here both are learned from the events a scheduler sees (``known=1`` uses the true values instead):

* **c** — allocation counts with a Laplace prior: ĉ_i = (n_i + a) / (n + k·a), ``prior`` a = 1. ``scope=global``
  (default) counts every allocation, so ĉ_i estimates p_i, DAPI's weight; ``scope=drop`` counts only the tasks
  allocated to the drop point deciding, so ĉ_ij estimates P(P_i | D_j) = p_i q_ij / Σ_l p_l q_lj.
* **μ** — transfer times inferred from the calls to ``choose``: when drop point D_j chose a Ψg robot at t and is
  next asked at t' while someone has waited since before t', the fixed-base robot was busy till t', so t' − t is
  one Ψg transfer. Gaps with an idle spell, a fixed-base robot down, or a choice overridden (the chosen robot is
  still waiting) are not used. μ̂_g = 1 / m̂_g with m̂_g = (Σ samples_g + m̄) / (n_g + 1): one pseudo-sample at the
  pooled mean m̄ of all groups; before any sample every μ̂ is equal.

Ties (equal c·μ) go FCFS, then to the lower robot id, as every scheduler's. Deterministic: no random draw.
``known=1``: c_i = p_i (the generator's probabilities, as the oracle gets them) and equal μ — the scenario has one
transfer time for every task type, so μ drops out; ``scope=drop`` has no known values here (no drop table).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mrsched.errors import InputError
from mrsched.registry import BadOption, Options, configure, option
from mrsched.scheduling.base import Scheduler, SchedulerContext, WaitingRobot, fcfs_key
from mrsched.types import Task

#: cmu:scope values: c from every allocation (estimates p_i) or from the deciding drop point's allocations only.
SCOPES = ("global", "drop")


@dataclass(frozen=True)
class CMuOptions(Options):
    """Options of ``cmu`` (the cμ rule), declared once: the registry, the CLI and docs/options.md read them."""

    known: bool = option(False, "use the true p_i (as the oracle gets them) instead of learned counts")
    scope: str = option("global", "c from every allocation (global) or from the deciding drop point's (drop)",
                        choices=SCOPES)
    prior: float = option(1.0, "Laplace prior a of the allocation counts", gt=0)

    def check(self) -> None:
        if self.known and self.scope == "drop":
            raise BadOption("known", "known=1 uses the true p_i (global); scope=drop has no known values")


class CMuScheduler(Scheduler):
    """Serves the waiting robot with the largest estimated c·μ of its task type; ties FCFS, then lower id."""

    name = "cmu"

    def __init__(self, true_p: Sequence[float] | None = None, options: CMuOptions | None = None,
                 **changes: Any) -> None:
        o = self.options = configure(CMuOptions, options, changes)
        self.known, self.scope, self.prior = o.known, o.scope, float(o.prior)
        if self.known and true_p is None:
            raise InputError("cmu:known=1 needs the true pickup probabilities (true_p)")
        self.true_p = None if true_p is None else [float(x) for x in true_p]
        self._counts: list[list[int]] = []  # [drop][group] allocations; row n_drops = every drop point
        self._xfer_sum: list[float] = []
        self._xfer_n: list[int] = []
        self._last: dict[int, tuple[int, int, float]] = {}  # drop → (task, group, t) of its last choice

    def reset(self, ctx: SchedulerContext, rng: np.random.Generator) -> None:
        """Start a run with no allocation or transfer observed."""
        super().reset(ctx, rng)
        if self.known and self.true_p is not None and len(self.true_p) != ctx.n_groups:
            raise InputError(f"cmu:known=1 got {len(self.true_p)} probabilities for {ctx.n_groups} groups")
        self._counts = [[0] * ctx.n_groups for _ in range(ctx.n_drops + 1)]
        self._xfer_sum = [0.0] * ctx.n_groups
        self._xfer_n = [0] * ctx.n_groups
        self._last = {}

    # --- learning -------------------------------------------------------------------------------------
    def on_task_allocated(self, task: Task, group: int, t: float) -> None:
        """Count one arrival of ``group`` at the task's drop point and in the warehouse."""
        self._counts[task.drop][group] += 1
        self._counts[-1][group] += 1

    def on_drop_status(self, drop: int, up: bool, t: float) -> None:
        """A fixed-base robot went down or came back: the transfer in progress there is no clean sample."""
        self._last.pop(drop, None)

    def _observe_transfer(self, drop: int, waiting: Sequence[WaitingRobot], t: float) -> None:
        last = self._last.pop(drop, None)
        if last is None:
            return
        task, group, t0 = last
        if any(w.task == task for w in waiting):  # our choice was not served (an override): no sample
            return
        if t > t0 and any(w.arrival_s < t for w in waiting):  # someone waited: the robot was busy till t
            self._xfer_sum[group] += t - t0
            self._xfer_n[group] += 1

    def c(self, drop: int) -> list[float]:
        """The cost estimate of each group's task at ``drop``: true p_i (known), else Laplace-smoothed counts."""
        if self.known:
            return list(self.true_p or [])
        row = self._counts[-1] if self.scope == "global" else self._counts[drop]
        total, k = sum(row), len(row)
        return [(n + self.prior) / (total + k * self.prior) for n in row]

    def mean_transfer(self) -> list[float]:
        """Each group's estimated mean transfer time (s); all 1.0 before any sample (only ratios matter)."""
        n_all = sum(self._xfer_n)
        if self.known or n_all == 0:
            return [1.0] * len(self._xfer_n)
        pooled = sum(self._xfer_sum) / n_all
        return [(s + pooled) / (n + 1) for s, n in zip(self._xfer_sum, self._xfer_n, strict=True)]

    def index(self, drop: int) -> list[float]:
        """c·μ of each group at ``drop``: the priority the rule serves by (largest first)."""
        return [c / m for c, m in zip(self.c(drop), self.mean_transfer(), strict=True)]

    # --- deciding -------------------------------------------------------------------------------------
    def choose(self, drop: int, waiting: Sequence[WaitingRobot], t: float) -> WaitingRobot:
        """The waiting robot of the group with the largest c·μ; equal indices go FCFS, then to the lower id."""
        self._observe_transfer(drop, waiting, t)
        idx = self.index(drop)
        w = min(waiting, key=lambda w: (-idx[w.group], *fcfs_key(w)))
        self._last[drop] = (w.task, w.group, float(t))
        return w

    def snapshot(self) -> dict[str, Any]:
        """ĉ (warehouse, and per drop point with scope=drop), the mean transfer estimates and their sample counts."""
        out: dict[str, Any] = {
            "c": [round(x, 4) for x in self.c(0)] if self.scope == "global" else None,
            "mean_transfer_s": [round(x, 3) for x in self.mean_transfer()],
            "transfer_samples": list(self._xfer_n),
        }
        if self.scope == "drop":
            out["c_by_drop"] = [[round(x, 4) for x in self.c(j)] for j in range(self.ctx.n_drops)]
        return out
