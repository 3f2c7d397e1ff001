"""``mrsched bench`` end to end on a tiny grid, and bad input → one line, exit 2, nothing written."""

from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest

from mrsched.bench.grid import SUMMARY_COLUMNS
from mrsched.bench.report import load_outputs
from mrsched.cli import main

BAD_INPUT = [
    ["--seeds", "5-2"], ["--seeds", "x"], ["--planners", "astar,nope"], ["--schedulers", "fcfs,nope"],
    ["--schedulers", "darts:bogus=1"], ["--workers", "0"], ["--tasks", "0"], ["--executor", "dask"],
    ["--address", "127.0.0.1:6379"], ["--planners", "cbs:replan=bogus"], ["--planners", "cbs:foo=1"],
    ["--planners", "cbs:replan"], ["--model", "hover"],
]


@pytest.mark.parametrize("args", BAD_INPUT)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, args):
    # in this process (a new one per case spent ~5 s importing the bench stack): main() is what
    # ``python -m mrsched`` runs, and test_bad_input_from_a_shell checks that process once
    out = tmp_path / "out"
    assert main(["bench", "--planners", "astar", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("mrsched: error:")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_bad_input_from_a_shell_is_one_line_exit_2_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "mrsched", "bench", "--planners", "astar", "--out", str(out),
                           *BAD_INPUT[0]], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert proc.stderr.startswith("mrsched: error:")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_out_that_is_a_file_is_refused_before_running(tmp_path):
    out = tmp_path / "file"
    out.write_text("keep me")
    assert main(["bench", "--planners", "astar", "--seeds", "0", "--tasks", "5", "--out", str(out)]) == 2
    assert out.read_text() == "keep me" and [f.name for f in tmp_path.iterdir()] == ["file"]


def test_bench_writes_every_output(tmp_path, capsys):
    out = tmp_path / "bench"
    rc = main(["bench", "--planners", "astar", "--schedulers", "fcfs,darts", "--seeds", "0-1", "--tasks", "20",
               "--workers", "2", "--out", str(out)])
    assert rc == 0
    names = {f.name for f in out.iterdir()}
    assert {"summary.csv", "tasks.parquet", "tables.md", "tables.csv", "tables.tex", "comparisons.csv",
            "tables.png", "waiting_by_group.png", "estimates.png", "estimates.parquet"} <= names
    assert not [f for f in tmp_path.iterdir() if f.name.startswith(".")]  # temp dir cleaned up
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary.columns[:len(SUMMARY_COLUMNS)]) == list(SUMMARY_COLUMNS)
    assert sorted(zip(summary.scheduler, summary.seed, strict=True)) == [
        ("darts", 0), ("darts", 1), ("fcfs", 0), ("fcfs", 1)]
    assert (summary.tasks_done == 20).all()
    tasks = pd.read_parquet(out / "tasks.parquet")
    assert len(tasks) == 4 * 20
    assert {"planner", "scheduler", "seed", "scenario", "waiting_s", "p_pickup"} <= set(tasks.columns)
    # Within a seed every scheduler sees the identical task stream.
    for seed in (0, 1):
        a, b = (tasks[(tasks.seed == seed) & (tasks.scheduler == s)].sort_values("id") for s in ("fcfs", "darts"))
        for col in ("created_s", "pickup", "drop"):
            assert a[col].tolist() == b[col].tolist()
    # The summary's sums are the sums of the task rows.
    for (sched, seed), g in tasks.groupby(["scheduler", "seed"]):
        row = summary[(summary.scheduler == sched) & (summary.seed == seed)].iloc[0]
        assert row.waiting_s == pytest.approx(g.waiting_s.sum(), abs=0.01)
        assert row.dapi == pytest.approx((g.waiting_s * g.p_pickup).sum(), abs=0.01)
    back = load_outputs(out)  # a results dir reads back for redrawing
    assert len(back.summary) == 4 and len(back.tasks) == 80 and set(back.estimates.scheduler) == {"darts"}
    printed = capsys.readouterr().out
    # 20 tasks, not the paper's 200: its sums are not comparable, so neither its values nor its planners are shown
    assert "Table IV" in printed and "4657.79" not in printed and "(paper)" not in printed and "| cbs" not in printed


def test_discounted_darts_is_its_own_row(tmp_path):
    out = tmp_path / "shift"
    rc = main(["bench", "--scenario", "paper-shift", "--planners", "astar", "--schedulers",
               "darts,darts:discount=0.9", "--seeds", "0", "--tasks", "20", "--workers", "1", "--out", str(out)])
    assert rc == 0
    summary = pd.read_csv(out / "summary.csv")
    assert summary.scheduler.tolist() == ["darts", "darts:discount=0.9"]
    assert "(paper)" not in (out / "tables.md").read_text()


def test_planner_options_are_their_own_row(tmp_path):
    out = tmp_path / "replan"
    rc = main(["bench", "--planners", "cbs, cbs:replan=all", "--schedulers", "fcfs", "--seeds", "0", "--tasks", "2",
               "--workers", "1", "--out", str(out)])
    assert rc == 0
    summary = pd.read_csv(out / "summary.csv")
    assert summary.planner.tolist() == ["cbs", "cbs:replan=all"]
    assert (summary.tasks_done == 2).all()
    assert "cbs:replan=all" in (out / "tables.md").read_text()


def test_model_flag_runs_every_run_kinematic_and_inf_is_recorded_as_off(tmp_path, capsys):
    """``--model kinematic`` is the ``execution.model`` override of every run (as run's ``--executor``), in the
    command and grid.json; ``--set kinematics.a_max=inf`` (off) is kept as 0, never as JSON's invalid
    ``Infinity``, in grid.json, the stored runs and the tables."""
    import json

    out = tmp_path / "bench"
    rc = main(["bench", "--planners", "astar", "--schedulers", "fcfs", "--seeds", "0", "--tasks", "4",
               "--workers", "1", "--model", "kinematic", "--set", "kinematics.a_max=inf",
               "--sweep", "kinematics.turn_rate=2.84,inf", "--out", str(out)])
    assert rc == 0
    grid = json.loads((out / "grid.json").read_text())
    assert grid["overrides"] == {"kinematics.a_max": 0.0, "execution.model": "kinematic"}
    assert grid["sweep"] == {"kinematics.turn_rate": [2.84, 0.0]}
    for f in [out / "grid.json", out / "tables.md", *(out / "runs").iterdir()]:
        assert "Infinity" not in f.read_text(), f
    assert "--model kinematic" in (out / "tables.md").read_text()
    grid_time = pd.read_csv(out / "summary.csv")["completion_s"]
    plain = tmp_path / "plain"
    assert main(["bench", "--planners", "astar", "--schedulers", "fcfs", "--seeds", "0", "--tasks", "4",
                 "--workers", "1", "--out", str(plain)]) == 0
    assert (grid_time > pd.read_csv(plain / "summary.csv")["completion_s"].iloc[0]).all()  # slower robots
