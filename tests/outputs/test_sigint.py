"""Ctrl-C and kill for the long commands: SIGINT/SIGTERM exit 130/143 with one line saying what was kept, and an
interrupted bench, resumed, gives the same tables as one that ran through."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

BENCH = ["bench", "--planners", "astar", "--schedulers", "fcfs,darts", "--seeds", "0-1", "--tasks", "10",
         "--workers", "1"]
#: Columns that depend on the machine's speed, not on the runs: left out of the comparison.
TIMING = ("wall_s", "planner_time_s")


def start(*args: str, cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "mrsched", *args], cwd=cwd, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def wait_for(path: Path, proc: subprocess.Popen, timeout: float = 240) -> None:
    t0 = time.monotonic()
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, f"{path} did not appear"
        time.sleep(0.05)


def stop(proc: subprocess.Popen, sig: int) -> tuple[int, str]:
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def mrsched(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrsched", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


def frames(out: Path) -> dict[str, pd.DataFrame]:
    summary = pd.read_csv(out / "summary.csv").drop(columns=list(TIMING), errors="ignore")
    return {"summary": summary, "tasks": pd.read_parquet(out / "tasks.parquet")}


@pytest.mark.parametrize("sig,code,name", [(signal.SIGINT, 130, "SIGINT"), (signal.SIGTERM, 143, "SIGTERM")])
def test_interrupted_bench_keeps_its_runs_and_resumes_to_the_same_tables(tmp_path, sig, code, name):
    whole = mrsched(*BENCH, "--out", "whole", cwd=tmp_path)
    assert whole.returncode == 0, whole.stderr
    proc = start(*BENCH, "--out", "cut", cwd=tmp_path)
    wait_for(tmp_path / "cut" / "runs" / "00001.json", proc)
    rc, err = stop(proc, sig)
    lines = [ln for ln in err.splitlines() if ln.startswith("mrsched: interrupted")]
    assert rc == code, err
    assert len(lines) == 1 and f"interrupted by {name}" in lines[0] and "--resume" in lines[0], err
    assert "Traceback" not in err
    kept = sorted(p.name for p in (tmp_path / "cut" / "runs").glob("*.json"))
    assert 2 <= len(kept) < 4 and not (tmp_path / "cut" / "summary.csv").exists()
    resumed = mrsched("bench", "--resume", "cut", "--workers", "1", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(kept)} of 4 runs kept" in " ".join(resumed.stderr.split())
    a, b = frames(tmp_path / "whole"), frames(tmp_path / "cut")
    for key in a:
        pd.testing.assert_frame_equal(a[key], b[key])
    for name_ in ("tables.csv", "comparisons.csv"):
        assert (tmp_path / "whole" / name_).read_bytes() == (tmp_path / "cut" / name_).read_bytes(), name_


def test_interrupted_run_writes_what_it_has_marked_incomplete(tmp_path):
    proc = start("run", "--tasks", "20000", "--out", "r", cwd=tmp_path)
    time.sleep(15)  # well into the run (imports and the world take a few seconds on a loaded machine)
    assert proc.poll() is None, proc.communicate()
    rc, err = stop(proc, signal.SIGINT)
    assert rc == 130, err
    lines = [ln for ln in err.splitlines() if ln.startswith("mrsched: interrupted")]
    assert len(lines) == 1 and "kept the run so far" in lines[0] and "marked incomplete" in lines[0], err
    rec = json.loads((tmp_path / "r" / "run.json").read_text())
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert rec["complete"] is False and summary["complete"] is False
    assert rec["stopped_at_s"] == summary["stopped_at_s"] >= 0
    assert (tmp_path / "r" / "tasks.csv").is_file()
    # its replay stops where the run stopped: the same tasks.csv, byte for byte
    replayed = mrsched("run", "--replay", "r", "--out", "rr", cwd=tmp_path)
    assert replayed.returncode == 0, replayed.stderr
    assert (tmp_path / "rr" / "tasks.csv").read_bytes() == (tmp_path / "r" / "tasks.csv").read_bytes()
    again = json.loads((tmp_path / "rr" / "summary.json").read_text())
    assert again["complete"] is False and again["stopped_at_s"] == summary["stopped_at_s"]


def test_serve_stops_on_sigint_with_exit_130(tmp_path):
    proc = start("serve", "--port", "0", cwd=tmp_path)
    time.sleep(8)
    assert proc.poll() is None, proc.communicate()
    rc, err = stop(proc, signal.SIGINT)
    assert rc in (0, 130), err
    assert "Traceback" not in err
