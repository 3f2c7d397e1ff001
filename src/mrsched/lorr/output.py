"""The LoRR 2024 output JSON (the start kit's ``--output``, what PlanViz opens), written atomically.

Keys as the kit writes them: ``actionModel`` ("MAPF_T"), ``version``, ``teamSize``, ``numTaskFinished``,
``makespan``, ``numPlannerErrors``, ``numScheduleErrors``, ``numEntryTimeouts``, ``start`` ([row, col, heading]
per robot), ``actualPaths`` and ``plannerPaths`` (comma-separated actions per robot), ``plannerTimes``,
``errors``, ``actualSchedule`` and ``plannerSchedule`` ("t:task" entries, comma-separated, per robot),
``scheduleErrors``, ``events`` ([timestep, robot, task, errands finished]) and ``tasks``
([id, release timestep, [row, col, row, col, ...]]).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from mrsched.lorr.grid import HEADINGS
from mrsched.lorr.problem import Problem
from mrsched.lorr.rules import ACTIONS
from mrsched.lorr.taskpool import TaskPool

_LETTERS = np.frombuffer(ACTIONS.encode(), dtype="S1")


def paths_json(actions: list[np.ndarray], n: int) -> list[str]:
    """One comma-separated action string per robot from per-step action arrays."""
    if not actions:
        return [""] * n
    mat = _LETTERS[np.stack(actions, axis=1)]  # (n, steps) of single letters
    with_commas = np.full((n, 2 * mat.shape[1] - 1), b",", dtype="S1")
    with_commas[:, ::2] = mat
    return [row.tobytes().decode() for row in with_commas]


def schedule_json(entries: list[list[tuple[int, int]]]) -> list[str]:
    return [",".join(f"{t}:{k}" for t, k in per) for per in entries]


def output_json(problem: Problem, pool: TaskPool, actions: list[np.ndarray], planned: list[np.ndarray],
                times: list[float], errors: list[list], busy_steps: np.ndarray, extra: dict | None = None) -> dict:
    cols = problem.cols
    tasks = []
    for k, t in pool.revealed:
        locs = []
        for c in problem.errands(k):
            locs += [c // cols, c % cols]
        tasks.append([k, t, locs])
    n = problem.team_size
    out = {
        "actionModel": "MAPF_T",
        "version": "2024 LoRR",
        "teamSize": n,
        "numTaskFinished": pool.finished,
        "sumOfCost": int(busy_steps.sum()),
        "makespan": int(busy_steps.max()) if n else 0,
        "numPlannerErrors": len(errors),
        "numScheduleErrors": len(pool.schedule_errors),
        "numEntryTimeouts": 0,
        "start": [[c // cols, c % cols, HEADINGS[0]] for c in problem.starts],
        "actualPaths": paths_json(actions, n),
        "plannerPaths": paths_json(planned, n),
        "plannerTimes": [round(x, 6) for x in times],
        "errors": errors,
        "actualSchedule": schedule_json(pool.actual_schedule),
        "plannerSchedule": schedule_json(pool.planner_schedule),
        "scheduleErrors": [list(e) for e in pool.schedule_errors],
        "events": [list(e) for e in pool.events],
        "tasks": tasks,
    }
    if extra:
        out.update(extra)
    return out


def write_json_atomic(path: Path, data: dict) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename: readers never see half a file."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(data, f, separators=(",", ":"))
    os.replace(tmp, path)
