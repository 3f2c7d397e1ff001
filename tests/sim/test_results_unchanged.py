"""Refactorings change no result: tasks.csv of paper × {astar, cbs, ecbs} × {fcfs, rm, mi, darts} × seeds 0–2
hashes to the values recorded before the architecture split (tests/data/results_hashes.json).

A change that is meant to alter results re-records them with ``python scripts/results_hashes.py --out
tests/data/results_hashes.json`` and says why in its commit.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
WANT = json.loads((REPO / "tests" / "data" / "results_hashes.json").read_text())
_spec = importlib.util.spec_from_file_location("results_hashes", REPO / "scripts" / "results_hashes.py")
results_hashes = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results_hashes)


@pytest.mark.parametrize("key", sorted(WANT))
def test_tasks_csv_unchanged(key: str) -> None:
    planner, scheduler, seed = key.split("/")
    name, digest = results_hashes.run_one((planner, scheduler, int(seed)))
    assert name == key
    assert digest == WANT[key], f"{key}: tasks.csv differs from the recorded run"
