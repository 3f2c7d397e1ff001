"""The command line's one voice (issue 25): every bad name or option is one line on stderr, exit 2, no traceback,
naming the flag (and the field), suggesting the nearest name, and hinting at a form that works."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"


def mrsched(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, timeout=600,
                          env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin", "MRSCHED_PURE_PYTHON": "1",
                               "COLUMNS": "240"})


def one_line_error(p: subprocess.CompletedProcess) -> str:
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    return lines[0]


@pytest.mark.parametrize("args,want", [
    (["run", "--scheduler", "dart"], "--scheduler: unknown scheduler 'dart' (did you mean 'darts'?)"),
    (["run", "--scheduler", "darts:discount=abc"], "--scheduler darts:discount: must be a number in (0, 1]"),
    (["run", "--scheduler", "darts:discont=0.9"], "--scheduler darts:discont: scheduler 'darts' takes no option "
                                                 "'discont' (did you mean 'discount'?)"),
    (["run", "--planner", "ecsb"], "--planner: unknown lifelong planner 'ecsb' (did you mean 'ecbs'?)"),
    (["run", "--planner", "astar:max_expansion=5"], "(did you mean 'max_expansions'?)"),
    (["run", "--w", "2"], "--w: lifelong planner 'astar' takes no option 'w'; it takes "
                          "astar:max_expansions=<value>, --time-limit"),
    (["run", "--planner", "ecbs", "--w", "0.5"], "--w: must be a number >= 1, got 0.5"),
    (["run", "--planner", "wecbs:bound=2"], "--planner wecbs:bound: wecbs's option 'bound' is now 'w'"),
    (["run", "--planner", "prioritized"], "--planner: 'prioritized' is not a lifelong planner here"),
    (["run", "--allocator", "auctoin"], "--allocator: unknown allocator 'auctoin' (did you mean 'auction'?)"),
    (["run", "--scenario", "papr"], "papr"),
    (["run", "--scenario", "."], "--scenario .: is a directory, not a file"),
    (["bench", "--seeds", "0,0,1"], "--seeds 0,0,1: seed 0 is given twice"),
    (["bench", "--schedulers", "fcfs,dart"], "--schedulers: unknown scheduler 'dart' (did you mean 'darts'?)"),
    (["bench", "--planners", "astr"], "--planners: unknown lifelong planner 'astr' (did you mean 'astar'?)"),
    (["bench", "--planners", "cbs", "--w", "2"], "--w: w applies to none of the planners cbs"),
    (["scenario", "check", "."], "scenario .: is a directory, not a file"),
    (["study", "analyze", ".", "--out", "x"], ".: is a directory, not a study database"),
])
def test_bad_input_is_one_line_naming_the_flag(args, want):
    line = one_line_error(mrsched(*args))
    assert want in line, line


def test_plan_names_the_solver_and_refuses_the_lifelong_name(tmp_path):
    line = one_line_error(mrsched("plan", "--map", "m", "--scen", "s", "--planner", "astar"))
    assert "--planner: 'astar' is not a one-shot solver here" in line and "'prioritized'" in line
    line = one_line_error(mrsched("plan", "--map", "m", "--scen", "s", "--planner", "lacan"))
    assert "(did you mean 'lacam'?)" in line


def test_version_and_short_help():
    p = mrsched("--version")
    assert p.returncode == 0 and p.stdout.startswith("mrsched ")
    for args in (["-h"], ["run", "-h"]):
        p = mrsched(*args)
        assert p.returncode == 0 and "Usage" in p.stdout


def test_help_shows_ranges():
    p = mrsched("scenario", "generate", "--help")
    assert p.returncode == 0 and "(0, 1.5]" in p.stdout
    p = mrsched("run", "--help")
    assert "not with --bag" in " ".join(p.stdout.split())


def test_plot_of_a_missing_directory_answers_before_loading_the_plotting_stack():
    line = one_line_error(mrsched("plot", "trajectories", "/nonexistent-run-dir"))
    assert "/nonexistent-run-dir: no such directory" in line
    code = ("import sys; from mrsched.cli import main; rc = main(['plot', 'trajectories', '/nonexistent']); "
            "print(rc, 'matplotlib' in sys.modules, 'pyarrow' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                         env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"})
    assert out.stdout.split() == ["2", "False", "False"], out
