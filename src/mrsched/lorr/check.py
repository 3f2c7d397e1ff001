"""Validating a LoRR 2024 output JSON against its problem: ours or anyone's.

The checker replays ``actualPaths`` from ``start`` under the MAPF_T model (no move into a wall or off the map,
no vertex conflict, no swap), replays ``actualSchedule`` under the task rules (only open tasks, one robot per
task, no robot leaves a task it has opened, the pool refilled as the rules say), recomputes the events and the
tasks finished, and compares them with what the file claims (``events``, ``numTaskFinished``, ``tasks``).

A file that cannot be read as a LoRR output (not JSON, a key missing, a wrong type) is bad input
(``InputError``); a readable file that breaks a rule gets a ``CheckReport`` with ``ok`` False and the first
problem found.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mrsched.errors import InputError
from mrsched.lorr.grid import HEADINGS, Grid
from mrsched.lorr.problem import Problem
from mrsched.lorr.rules import CODE_OF, advance, first_violation
from mrsched.lorr.taskpool import TaskPool


@dataclass
class CheckReport:
    steps: int
    finished: int  # tasks finished, recomputed
    claimed: int | None  # numTaskFinished in the file
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems


def _need(data: dict, key: str, kind: type, where: str):
    if key not in data:
        raise InputError(f"missing key {key!r}", where=where)
    if not isinstance(data[key], kind):
        raise InputError(f"{key} must be a {kind.__name__}, got {type(data[key]).__name__}", where=where)
    return data[key]


def read_output(path: str | Path) -> dict:
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise InputError(f"cannot read it ({e.__class__.__name__})", where=str(path)) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"not JSON ({e})", where=str(path)) from None
    if not isinstance(data, dict):
        raise InputError("expected a JSON object", where=str(path))
    for key, kind in (("teamSize", int), ("start", list), ("actualPaths", list)):
        _need(data, key, kind, str(path))
    return data


_LUT = np.full(256, -1, dtype=np.int8)
for _letter, _code in CODE_OF.items():
    _LUT[ord(_letter)] = _code


def _codes(path: str) -> np.ndarray | None:
    """Action codes of one well-formed path ('F,R,W'), or None (left to the token-by-token reading)."""
    if not path:
        return np.zeros(0, dtype=np.int8)
    if len(path) % 2 == 0 or path[1::2] != "," * (len(path) // 2) or not path.isascii():
        return None
    codes = _LUT[np.frombuffer(path[::2].encode(), dtype=np.uint8)]
    return codes if (codes >= 0).all() else None


def _parse_paths(paths: list, n: int, where: str) -> tuple[np.ndarray | None, str | None]:
    """(steps x n action codes, None) or (None, the first problem)."""
    if len(paths) != n:
        return None, f"actualPaths has {len(paths)} entries for {n} robots"
    rows = []
    for a, p in enumerate(paths):
        if not isinstance(p, str):
            raise InputError(f"actualPaths[{a}] must be a string", where=where)
        codes = _codes(p)
        if codes is None:
            tokens = p.split(",")
            bad = next((x for x in tokens if x not in CODE_OF), p)
            return None, f"robot {a}: unknown action {bad!r} in actualPaths (MAPF_T allows F, R, C, W)"
        rows.append(codes)
    lengths = {r.size for r in rows}
    if len(lengths) > 1:
        return None, f"actualPaths differ in length ({min(lengths)} to {max(lengths)} actions)"
    steps = lengths.pop() if lengths else 0
    return (np.stack(rows, axis=1) if rows else np.zeros((steps, 0), dtype=np.int8)), None


def _parse_schedule(entries: list, n: int, where: str) -> list[list[tuple[int, int]]]:
    if len(entries) != n:
        raise InputError(f"actualSchedule has {len(entries)} entries for {n} robots", where=where)
    out = []
    for a, text in enumerate(entries):
        if not isinstance(text, str):
            raise InputError(f"actualSchedule[{a}] must be a string", where=where)
        per = []
        for item in filter(None, text.replace(";", ",").split(",")):
            try:
                t, k = item.split(":")
                per.append((int(t), int(k)))
            except ValueError:
                raise InputError(f"actualSchedule[{a}]: expected 'timestep:task', got {item!r}",
                                 where=where) from None
        out.append(per)
    return out


def check_output(data: dict, problem: Problem, where: str = "output") -> CheckReport:
    n = problem.team_size
    claimed = data.get("numTaskFinished")
    report = CheckReport(steps=0, finished=0, claimed=claimed if isinstance(claimed, int) else None)
    if data["teamSize"] != n:
        report.problems.append(f"teamSize {data['teamSize']} but the problem has {n} robots")
        return report
    grid = Grid.of(problem)
    heads = np.zeros(n, dtype=np.int8)
    if len(data["start"]) != n:
        report.problems.append(f"start has {len(data['start'])} entries for {n} robots")
        return report
    for a, (s, cell) in enumerate(zip(data["start"], problem.starts, strict=True)):
        if not (isinstance(s, list) and len(s) == 3 and s[2] in HEADINGS):
            raise InputError(f"start[{a}] must be [row, col, heading], got {s!r}", where=where)
        if s[0] * problem.cols + s[1] != cell:
            report.problems.append(f"robot {a} starts at {s[:2]}, the problem says {list(problem.row_col(cell))}")
            return report
        heads[a] = HEADINGS.index(s[2])
    actions, why = _parse_paths(data["actualPaths"], n, where)
    if why:
        report.problems.append(why)
        return report
    report.steps = actions.shape[0]
    schedule = _parse_schedule(_need(data, "actualSchedule", list, where), n, where)
    changes: dict[int, list[tuple[int, int]]] = {}
    for a, per in enumerate(schedule):
        for t, k in per:
            if not 1 <= t <= report.steps:
                report.problems.append(f"robot {a}: schedule entry at timestep {t}, outside 1..{report.steps}")
                return report
            changes.setdefault(t, []).append((a, k))
    pool = TaskPool(problem)
    pool.reveal(0)
    nodes = grid.nodes(problem.starts).astype(np.int64)
    proposal = np.full(n, -1, dtype=np.int64)
    for t in range(1, report.steps + 1):
        nxt, heads = advance(grid.nbr, nodes, heads, actions[t - 1])
        bad = first_violation(nodes, nxt, grid.n_nodes)
        if bad is not None:
            who = f"robots {bad.robot} and {bad.other}" if bad.other >= 0 else f"robot {bad.robot}"
            report.problems.append(f"timestep {t}: {bad.kind} ({who})")
            return report
        nodes = nxt
        for a, k in changes.get(t, ()):
            proposal[a] = k
        why_not = pool.refusal(proposal)
        if why_not is not None:
            task, a, b, what = why_not
            report.problems.append(f"timestep {t}: schedule gives task {task} to robot {a}: {what}")
            return report
        pool.update(proposal, grid.cell_of[nodes], t)
        proposal = pool.assignment.copy()
        # a robot freed by finishing its task has no task until its schedule says otherwise
    report.finished = pool.finished
    events = data.get("events")
    if events is not None:
        mine = [list(e) for e in pool.events]
        theirs = [list(e) for e in events] if isinstance(events, list) else None
        if theirs != mine:
            first = next((k for k, (x, y) in enumerate(zip(mine, theirs or [], strict=False)) if x != y),
                         min(len(mine), len(theirs or [])))
            got = theirs[first] if theirs and first < len(theirs) else None
            want = mine[first] if first < len(mine) else None
            report.problems.append(f"events differ from the replay at event {first}: file {got}, replay {want}")
    if report.claimed is not None and report.claimed != report.finished:
        report.problems.append(f"numTaskFinished says {report.claimed}, the replay finishes {report.finished}")
    tasks = data.get("tasks")
    if isinstance(tasks, list):
        for entry in tasks:
            if not (isinstance(entry, list) and len(entry) == 3 and isinstance(entry[0], int)):
                raise InputError(f"tasks entries must be [id, release, [row, col, ...]], got {entry!r}", where=where)
            k, _, locs = entry
            cells = [locs[i] * problem.cols + locs[i + 1] for i in range(0, len(locs) - 1, 2)]
            if k < 0 or tuple(cells) != problem.errands(k):
                report.problems.append(f"task {k}: errands {locs} are not line {k % len(problem.tasks)} of the "
                                       "tasks file")
                break
    return report
