"""Whole runs on small problems: valid outputs for every scheduler, determinism, partial output as it goes,
and the command line end to end."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from lorr_problems import SMALL, write_problem

from mrsched.lorr.check import check_output
from mrsched.lorr.problem import read_problem
from mrsched.lorr.run import LorrRun


def strip_times(out: dict) -> dict:
    return {k: v for k, v in out.items() if k != "plannerTimes"}


@pytest.mark.parametrize("assign", ["greedy", "hungarian", "rematch", "auction"])
def test_every_scheduler_gives_a_valid_output_that_finishes_tasks(assign) -> None:
    p = read_problem(SMALL)
    out = LorrRun(p, assign=assign).run(120)
    report = check_output(out, p)
    assert report.ok, report.problems
    assert out["numPlannerErrors"] == 0 and out["numScheduleErrors"] == 0
    assert report.finished == out["numTaskFinished"] >= 15
    assert len(out["actualPaths"][0].split(",")) == 120


def test_same_seed_same_output() -> None:
    p = read_problem(SMALL)
    a = LorrRun(p, assign="rematch", seed=3).run(60)
    b = LorrRun(p, assign="rematch", seed=3).run(60)
    assert strip_times(a) == strip_times(b)


def test_a_dense_random_problem_stays_valid(tmp_path) -> None:
    rng = np.random.default_rng(5)
    rows = ["".join("@" if rng.random() < 0.15 else "." for _ in range(9)) for _ in range(9)]
    free = [k for k, ch in enumerate("".join(rows)) if ch == "."]
    starts = rng.choice(free, size=len(free) // 3, replace=False).tolist()
    tasks = [rng.choice(free, size=2).tolist() for _ in range(60)]
    path = write_problem(tmp_path, rows, starts, tasks, reveal=1.5)
    p = read_problem(path)
    out = LorrRun(p, assign="greedy", seed=1).run(150)
    assert check_output(out, p).ok and out["numPlannerErrors"] == 0


def test_long_runs_write_valid_partial_output(tmp_path) -> None:
    p = read_problem(SMALL)
    dest = tmp_path / "out.json"
    seen = []

    def peek(step) -> None:
        if step.t in (5, 30):
            partial = json.loads(dest.read_text())
            report = check_output(partial, p)
            seen.append((step.t, report.ok, report.steps))

    LorrRun(p).run(40, dest, save_every_s=0.0, on_step=peek)
    assert seen == [(5, True, 4), (30, True, 29)]
    assert not (tmp_path / "out.json.tmp").exists()
    assert check_output(json.loads(dest.read_text()), p).steps == 40


def test_cli_run_then_check(tmp_path) -> None:
    out = tmp_path / "o.json"
    run = subprocess.run([sys.executable, "-m", "mrsched", "lorr", "run", str(SMALL), "--steps", "50", "--assign",
                          "hungarian", "--out", str(out), "--quiet"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "tasks finished in 50 steps" in run.stdout
    check = subprocess.run([sys.executable, "-m", "mrsched", "lorr", "check", str(out), str(SMALL)],
                           capture_output=True, text=True)
    assert check.returncode == 0 and "valid; 50 steps" in check.stdout
    data = json.loads(out.read_text())
    assert data["actionModel"] == "MAPF_T" and data["start"][0][2] == "E"
    bad = subprocess.run([sys.executable, "-m", "mrsched", "lorr", "run", str(SMALL), "--assign", "nearest",
                          "--out", str(tmp_path / "x.json")], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown scheduler 'nearest'" in bad.stderr


def test_batch_schedulers_fall_back_to_greedy_above_the_pair_limit(monkeypatch) -> None:
    import mrsched.lorr.assign as assign

    p = read_problem(SMALL)
    monkeypatch.setattr(assign, "BATCH_LIMIT", 20)  # 8 robots x 12 tasks at step 0 is over it
    small_limit = LorrRun(p, assign="rematch").run(60)
    assert check_output(small_limit, p).ok
    monkeypatch.setattr(assign, "BATCH_LIMIT", 0)  # always over: exactly the greedy rule on free robots
    assert strip_times(LorrRun(p, assign="hungarian").run(60)) == strip_times(LorrRun(p, assign="greedy").run(60))


@pytest.mark.parametrize("assign", ["greedy", "rematch"])
def test_an_independent_recount_agrees(assign) -> None:
    from replay import recount

    p = read_problem(SMALL)
    out = LorrRun(p, assign=assign).run(150)
    assert recount(out, SMALL) == out["numTaskFinished"] >= 15
