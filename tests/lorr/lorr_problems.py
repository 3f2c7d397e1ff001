"""LoRR test problems: the one shipped in tests/data/lorr and small ones written per test (nothing outside the
repository).

A module of its own (not conftest): ``from conftest import`` finds whichever conftest was imported first."""

from __future__ import annotations

import json
from pathlib import Path

SMALL = Path(__file__).resolve().parents[1] / "data" / "lorr" / "small" / "small_8.json"


def write_problem(root: Path, rows: list[str], starts: list[int], tasks: list[list[int]], *, reveal: float = 1.0,
                  team: int | None = None, **override) -> Path:
    """A LoRR 2024 problem in ``root``: map rows, start cells, tasks as lists of errand cells."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "p.map").write_text(f"type octile\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n" + "\n".join(rows)
                                + "\n")
    (root / "p.agents").write_text(f"{len(starts)}\n" + "".join(f"{c}\n" for c in starts))
    (root / "p.tasks").write_text(f"{len(tasks)}\n" + "".join(",".join(map(str, t)) + "\n" for t in tasks))
    data = {"mapFile": "p.map", "agentFile": "p.agents", "teamSize": team or len(starts), "taskFile": "p.tasks",
            "numTasksReveal": reveal, "version": "2024 LoRR"}
    data.update(override)
    path = root / "p.json"
    path.write_text(json.dumps(data))
    return path
