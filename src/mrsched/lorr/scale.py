"""A LoRR problem with a larger team on the same map and tasks: the file's start cells kept, the rest drawn
(seeded) from the other free cells. How the unshipped 5,000- and 10,000-agent warehouses are made from
warehouse_large_4000 (not published instances: their start cells are ours)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mrsched.errors import InputError
from mrsched.lorr.problem import read_problem


def more_starts(passable: np.ndarray, starts: tuple[int, ...], team: int, seed: int) -> list[int]:
    """``starts`` (the first ``team`` if there are more), then distinct free cells drawn with ``seed``."""
    keep = list(starts[:team])
    if len(keep) == team:
        return keep
    free = np.flatnonzero(passable)
    free = free[~np.isin(free, np.asarray(keep, dtype=np.int64))]
    if free.size < team - len(keep):
        raise InputError(f"{team} robots but the map has {len(starts) + free.size} free cells", where="team")
    drawn = np.random.default_rng(seed).choice(free, size=team - len(keep), replace=False)
    return keep + sorted(int(c) for c in drawn)


def write_scaled(problem_path: str | Path, team: int, seed: int, out_dir: str | Path) -> Path:
    """Write ``<name>_<team>`` (problem JSON and agents file) into ``out_dir``; map and tasks by absolute path."""
    src = Path(problem_path).resolve()
    problem = read_problem(src)
    data = json.loads(src.read_text(encoding="utf-8"))
    starts = more_starts(problem.passable, problem.starts, team, seed)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = problem.name.rsplit("_", 1)[0] if problem.name.rsplit("_", 1)[-1].isdigit() else problem.name
    name = f"{stem}_{team}"
    agents = out_dir / f"{name}.agents"
    tmp = agents.with_name(agents.name + ".tmp")
    tmp.write_text(f"{team}\n" + "".join(f"{c}\n" for c in starts), encoding="utf-8")
    tmp.replace(agents)
    data.update(mapFile=str((src.parent / data["mapFile"]).resolve()),
                taskFile=str((src.parent / data["taskFile"]).resolve()), agentFile=agents.name, teamSize=team)
    out = out_dir / f"{name}.json"
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=4) + "\n", encoding="utf-8")
    tmp.replace(out)
    return out
