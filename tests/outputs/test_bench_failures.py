"""A run that stalls is recorded with its reason while the grid goes on; the bench exits 1 listing it."""

from __future__ import annotations

import pandas as pd

from mrsched.cli import main


def test_a_stalled_run_is_recorded_and_the_grid_goes_on(tmp_path, capsys):
    out = tmp_path / "b"
    # a transfer of 100000 s cannot finish within the simulator's time bound: that run stalls, the other does not
    rc = main(["bench", "--planners", "astar", "--schedulers", "fcfs", "--seeds", "0", "--tasks", "2", "--workers",
               "1", "--sweep", "task.service_time_s=55,100000", "--out", str(out)])
    assert rc == 1
    err = capsys.readouterr().err
    assert "run 1 failed (astar fcfs seed 0): SimulationError: 2 tasks not done after" in err
    assert "1 of 2 runs failed" in err
    failures = pd.read_csv(out / "failures.csv")
    assert failures.run.tolist() == [1] and failures["task.service_time_s"].tolist() == [100000]
    assert "tasks not done after" in failures.reason[0]
    summary = pd.read_csv(out / "summary.csv")
    assert summary["task.service_time_s"].tolist() == [55] and (summary.tasks_done == 2).all()
    # resuming keeps the recorded failure and runs nothing again
    assert main(["bench", "--resume", str(out), "--workers", "1"]) == 1
    assert "2 of 2 runs kept, 0 to run" in " ".join(capsys.readouterr().err.split())
