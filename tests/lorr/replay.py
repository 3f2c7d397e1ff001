"""An independent recount of a LoRR output's tasks finished: plain Python over the raw files and the output JSON,
sharing no code with mrsched.lorr (its checker reuses the run's task pool and move rules; this does not).

It replays ``actualPaths`` from ``start`` (moves inside the map and off obstacles, no two robots in one cell, no
swaps) and ``actualSchedule`` ("t:task": the robot holds the task from timestep t on), and counts the errands a
robot reaches, one a step, in order, on the timestep after its move: a task counts when its last errand is reached.
"""

from __future__ import annotations

import json
from pathlib import Path

STEP = {"E": (0, 1), "S": (1, 0), "W": (0, -1), "N": (-1, 0)}
CLOCK = "ESWN"


def _numbers(path: Path) -> list[str]:
    lines = [s.strip() for s in path.read_text().splitlines()]
    return [s for s in lines if s and not s.startswith("#")]


def recount(output: dict, problem_json: Path) -> int:
    spec = json.loads(problem_json.read_text())
    base = problem_json.parent
    lines = _numbers(base / spec["mapFile"])
    height = int(next(s.split()[1] for s in lines if s.lower().startswith("height")))
    width = int(next(s.split()[1] for s in lines if s.lower().startswith("width")))
    rows = lines[lines.index("map") + 1:][:height]
    task_lines = _numbers(base / spec["taskFile"])
    tasks = [[int(c) for c in s.split(",")] for s in task_lines[1:int(task_lines[0]) + 1]]
    n = len(output["start"])
    pos = [(r, c) for r, c, _ in output["start"]]
    head = [h for _, _, h in output["start"]]
    paths = [p.split(",") if p else [] for p in output["actualPaths"]]
    steps = len(paths[0]) if n else 0
    holds: list[dict[int, int]] = []  # per robot: timestep -> task given then
    for entry in output["actualSchedule"]:
        holds.append({int(t): int(k) for t, k in (x.split(":") for x in entry.split(",") if x)})
    task_of = [-1] * n
    done: dict[int, int] = {}  # task -> errands reached
    finished = 0
    for t in range(1, steps + 1):
        for a in range(n):
            if t in holds[a]:
                task_of[a] = holds[a][t]
        nxt = []
        for a in range(n):
            act = paths[a][t - 1]
            r, c = pos[a]
            if act == "F":
                dr, dc = STEP[head[a]]
                r, c = r + dr, c + dc
                if not (0 <= r < height and 0 <= c < width) or rows[r][c] in "@T":
                    raise AssertionError(f"t={t} robot {a}: moves into a wall or off the map")
            elif act in "RC":
                head[a] = CLOCK[(CLOCK.index(head[a]) + (1 if act == "R" else 3)) % 4]
            elif act != "W":
                raise AssertionError(f"t={t} robot {a}: action {act!r}")
            nxt.append((r, c))
        if len(set(nxt)) != n:
            raise AssertionError(f"t={t}: two robots in one cell")
        where = {p: a for a, p in enumerate(pos)}
        for a in range(n):
            b = where.get(nxt[a])
            if b is not None and b != a and nxt[b] == pos[a]:
                raise AssertionError(f"t={t}: robots {a} and {b} swap")
        pos = nxt
        for a in range(n):
            k = task_of[a]
            if k < 0:
                continue
            errands = tasks[k % len(tasks)]
            i = done.get(k, 0)
            if divmod(errands[i], width) == pos[a]:
                done[k] = i + 1
                if i + 1 == len(errands):
                    finished += 1
                    task_of[a] = -1
    return finished
