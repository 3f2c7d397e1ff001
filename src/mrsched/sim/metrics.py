"""Per-task records and the paper's metrics (docs/design.md §2): sums over the tasks, means, makespan, DAPI."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mrsched.sim.view import RunCounters
from mrsched.types import TaskRecord

TASK_COLUMNS = (
    "id", "robot", "robot_name", "group", "pickup", "drop", "created_s", "allocated_s", "start_s",
    "pickup_arrival_s", "loaded_s", "bay_granted_s", "drop_arrival_s", "transfer_start_s", "transfer_end_s",
    "held_s", "waiting_s", "completion_s", "p_pickup", "p_task", "reallocations",
)


@dataclass
class RunResult:
    """What one run leaves behind: task records, the summary, the scheduler's beliefs, supervisor overrides."""

    records: list[TaskRecord]
    summary: dict[str, Any]
    estimates: list[dict[str, Any]] = field(default_factory=list)
    overrides: list[dict[str, Any]] = field(default_factory=list)
    faults: list[dict[str, Any]] | None = None  # every fault that happened (None: the run could have none)
    operator: list[dict[str, Any]] = field(default_factory=list)  # operator fault commands, as overrides are logged


def task_row(rec: TaskRecord) -> dict[str, Any]:
    """One tasks.csv row (1-based names as in the paper: M1, Ψ1 → group 1, P1, D1)."""
    done = rec.done
    return {
        "id": rec.id,
        "robot": rec.robot,
        "robot_name": f"M{rec.robot + 1}" if rec.robot >= 0 else "",
        "group": rec.group + 1,
        "pickup": f"P{rec.pickup + 1}",
        "drop": f"D{rec.drop + 1}",
        "created_s": rec.created_s,
        "allocated_s": rec.allocated_s,
        "start_s": rec.start_s,
        "pickup_arrival_s": rec.pickup_arrival_s,
        "loaded_s": rec.loaded_s,
        "bay_granted_s": rec.bay_granted_s,
        "drop_arrival_s": rec.drop_arrival_s,
        "transfer_start_s": rec.transfer_start_s,
        "transfer_end_s": rec.transfer_end_s,
        "held_s": round(rec.bay_granted_s - rec.loaded_s, 3) if done else None,
        "waiting_s": round(rec.waiting_s, 3) if done else None,
        "completion_s": round(rec.completion_s, 3) if done else None,
        "p_pickup": rec.p_pickup,
        "p_task": round(rec.p_task, 6),
        "reallocations": rec.reallocations,
    }


def tasks_csv(records: list[TaskRecord]) -> str:
    """tasks.csv as text: one row per task, every timestamp; deterministic formatting."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=TASK_COLUMNS, lineterminator="\n")
    w.writeheader()
    for rec in records:
        w.writerow({k: ("" if v is None else v) for k, v in task_row(rec).items()})
    return buf.getvalue()


def summarize_records(records: list[TaskRecord]) -> dict[str, float]:
    """The paper's sums over the tasks (Tables II–IV), their means, and the breakdown of completion time."""
    done = [r for r in records if r.done]
    n = len(done)
    wait = [r.waiting_s for r in done]
    held = [r.bay_granted_s - r.loaded_s for r in done]
    comp = [r.completion_s for r in done]
    out: dict[str, float] = {
        "tasks": len(records),
        "tasks_done": n,
        "completion_s": round(sum(comp), 3),
        "waiting_s": round(sum(wait), 3),
        "dapi": round(sum(w * r.p_pickup for w, r in zip(wait, done, strict=True)), 3),
        "dapi_task": round(sum(w * r.p_task for w, r in zip(wait, done, strict=True)), 3),
        # Time a loaded robot held at its loading cell because its drop point's bay was full: queueing for the
        # drop point that W (measured from the bay) leaves out; reported so schedulers can be compared with it.
        "held_s": round(sum(held), 3),
        "dapi_with_hold": round(sum((w + h) * r.p_pickup for w, h, r in zip(wait, held, done, strict=True)), 3),
    }
    if n:
        first = min(r.created_s for r in records)
        end = max(r.transfer_end_s for r in done)
        makespan = end - first
        out.update({
            "mean_completion_s": round(out["completion_s"] / n, 3),
            "mean_waiting_s": round(out["waiting_s"] / n, 3),
            "mean_dapi": round(out["dapi"] / n, 3),
            "makespan_s": round(makespan, 3),
            "throughput_per_h": round(n / makespan * 3600.0, 3) if makespan > 0 else 0.0,
            "mean_allocation_delay_s": round(sum(r.start_s - r.created_s for r in done) / n, 3),
            "mean_travel_s": round(sum((r.pickup_arrival_s - r.start_s) + (r.drop_arrival_s - r.bay_granted_s)
                                       for r in done) / n, 3),
            "mean_loading_s": round(sum(r.loaded_s - r.pickup_arrival_s for r in done) / n, 3),
            "mean_held_s": round(out["held_s"] / n, 3),
            "mean_transfer_s": round(sum(r.transfer_end_s - r.transfer_start_s for r in done) / n, 3),
        })
    return out


@dataclass(frozen=True)
class RunInfo:
    """What ran: recorded in summary.json beside the metrics."""

    seed: int
    planner: str
    scheduler: str
    scenario: str
    sim_time_s: int


def summarize(records: list[TaskRecord], counters: RunCounters, info: RunInfo, wall_s: float) -> dict[str, Any]:
    """summary.json of a run: the task metrics, the run's counters, and what ran."""
    s: dict[str, Any] = summarize_records(records)
    c = counters
    s.update({
        "collisions": c.collisions,
        "blocked_moves": c.blocked_moves,
        "replans": c.replans,
        "deadlock_replans": c.deadlock_replans,
        "fallbacks": c.fallbacks,
        "planner_calls": c.planner_calls,
        "planner_time_s": round(c.planner_time_s, 3),
        "planner_expansions": c.planner_expansions,
        "delayed_moves": c.delayed_moves,
        "adg_waits": c.adg_waits,
        "delay_replans": c.delay_replans,
        "robot_faults": c.robot_faults,
        "drop_faults": c.drop_faults,
        "cell_faults": c.cell_faults,
        "slowdowns": c.slowdowns,
        "reallocations": c.reallocations,
        "downtime_s": round(c.downtime_s, 3),
        "mean_fault_wait_s": round(sum(r.fault_wait_s for r in records) / len(records), 3) if records else 0.0,
        "sim_time_s": info.sim_time_s,
        "wall_s": round(wall_s, 3),
        "seed": info.seed,
        "planner": info.planner,
        "scheduler": info.scheduler,
        "scenario": info.scenario,
    })
    return s


def write_run(out: Path, result: RunResult) -> None:
    """Write tasks.csv, summary.json and estimates.json into ``out`` (created if needed)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "tasks.csv").write_text(tasks_csv(result.records))
    (out / "summary.json").write_text(json.dumps(result.summary, indent=2, ensure_ascii=False) + "\n")
    if result.estimates:
        (out / "estimates.json").write_text(json.dumps(result.estimates) + "\n")
    if result.overrides:
        (out / "overrides.json").write_text(json.dumps(result.overrides, indent=2) + "\n")
    if result.faults is not None:
        (out / "faults.json").write_text(json.dumps(result.faults, indent=2) + "\n")
    if result.operator:
        (out / "operator.json").write_text(json.dumps(result.operator, indent=2) + "\n")
