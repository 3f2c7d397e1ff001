"""``run --set`` and ``bench --sweep``: scenario fields from the command line, recorded in run.json; bad keys
and values are one line, exit 2, nothing written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import tomli_w

from mrsched.world.builtin import paper_scenario
from mrsched.world.scenario import scenario_to_dict


def mrsched(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def test_set_changes_the_run_like_an_edited_file_and_is_recorded(tmp_path):
    p = mrsched("run", "--tasks", "30", "--set", "task.arrival_rate_per_s=0.01", "--out", "a", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    data = scenario_to_dict(paper_scenario())
    data["task"]["arrival_rate_per_s"] = 0.01
    (tmp_path / "slow.toml").write_text(tomli_w.dumps(data))
    assert mrsched("run", "--tasks", "30", "--scenario", "slow.toml", "--out", "b", cwd=tmp_path).returncode == 0
    assert mrsched("run", "--tasks", "30", "--out", "c", cwd=tmp_path).returncode == 0
    tasks = {k: (tmp_path / k / "tasks.csv").read_bytes() for k in "abc"}
    assert tasks["a"] == tasks["b"] != tasks["c"]
    rec = json.loads((tmp_path / "a" / "run.json").read_text())
    assert rec["overrides"] == {"task.arrival_rate_per_s": 0.01}
    assert {k: rec[k] for k in ("scenario", "planner", "scheduler", "tasks", "seed")} == {
        "scenario": "paper", "planner": "astar", "scheduler": "fcfs", "tasks": 30, "seed": 0}
    assert rec["options"] == {"planner": {"time_limit_s": 10.0, "max_expansions": 200_000}, "scheduler": {}}
    assert json.loads((tmp_path / "c" / "run.json").read_text())["overrides"] == {}


def test_a_no_op_set_on_a_builtin_gives_the_same_tasks(tmp_path):
    for name, extra in (("plain", []), ("set", ["--set", "task.service_time_s=55", "--set", "name=paper"])):
        p = mrsched("run", "--tasks", "40", "--seed", "3", "--scheduler", "darts", *extra, "--out", name,
                    cwd=tmp_path)
        assert p.returncode == 0, p.stderr
    assert (tmp_path / "plain" / "tasks.csv").read_bytes() == (tmp_path / "set" / "tasks.csv").read_bytes()


@pytest.mark.parametrize("value, needle", [
    ("task.lod_time_s=3", "--set task.lod_time_s=3: unknown field 'lod_time_s' (did you mean load_time_s?)"),
    ("execution.delay_prob=x", "--set execution.delay_prob=x"),
    ("task.arrival_rate_per_s=-0.5", "--set task.arrival_rate_per_s=-0.5: must be > 0"),
    ("task.load_time_s=soon", "--set task.load_time_s=soon: must be a whole number"),
    ("task.p=[0.5, 0.5, 0, 0, 0.1]", "sum to 1.1"),
    ("groups[9].name=x", "groups has 5 entries"),
    ("arrival_rate_per_s", "expected KEY=VALUE"),
])
def test_bad_set_is_one_line_exit_2_nothing_written(tmp_path, value, needle):
    p = mrsched("run", "--tasks", "5", "--set", value, cwd=tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr, p.stderr
    assert needle in p.stderr
    assert list(tmp_path.iterdir()) == []


def test_run_saves_under_runs_by_default_and_explains_the_output(tmp_path):
    p = mrsched("run", "--tasks", "10", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert {f.name for f in run_dir.iterdir()} == {"tasks.csv", "summary.json", "run.json"}
    out = p.stdout
    assert "demand-aware performance index" in out and "Lower is better" in out
    assert f"runs/{run_dir.name}" in out and "Next: try --scheduler darts" in out and "mrsched bench" in out
    for label in ("blocked moves", "planner fallbacks"):
        assert sum(label in line for line in out.splitlines()) == 2  # its row and its legend line
    p = mrsched("run", "--tasks", "10", cwd=tmp_path)  # a second run gets a fresh directory
    assert p.returncode == 0 and len(list((tmp_path / "runs").iterdir())) == 2


def test_misspelled_key_fails_scenario_check(tmp_path):
    data = scenario_to_dict(paper_scenario())
    data["task"]["lod_time_s"] = 30
    f = tmp_path / "typo.toml"
    f.write_text(tomli_w.dumps(data))
    p = mrsched("scenario", "check", str(f), cwd=tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert f"{f}: [task]: unknown field 'lod_time_s' (did you mean load_time_s?)" in p.stderr


def test_sweep_adds_an_axis_and_a_column(tmp_path):
    p = mrsched("bench", "--planners", "astar", "--schedulers", "fcfs", "--seeds", "0-1", "--tasks", "15",
                "--workers", "1", "--sweep", "task.arrival_rate_per_s=0.02,0.03", "--sweep", "task.load_time_s=5,9",
                "--out", "b", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    s = pd.read_csv(tmp_path / "b" / "summary.csv")
    assert len(s) == 2 * 2 * 2
    assert sorted(set(zip(s["task.arrival_rate_per_s"], s["task.load_time_s"], strict=True))) == [
        (0.02, 5), (0.02, 9), (0.03, 5), (0.03, 9)]
    # Tables and plots show the axis (one column per sweep point); the paper's figures do not apply.
    md = (tmp_path / "b" / "tables.md").read_text()
    for label in ("astar · arrival_rate_per_s=0.02, load_time_s=5", "astar · arrival_rate_per_s=0.03, load_time_s=9"):
        assert label in md and label in p.stdout
    assert "(paper)" not in md and "sweep" in md
    cells = pd.read_csv(tmp_path / "b" / "tables.csv")
    assert cells.planner.nunique() == 4
    # A sweep point is the same run as --set with that value.
    one = s[(s["task.arrival_rate_per_s"] == 0.03) & (s["task.load_time_s"] == 9) & (s.seed == 1)].iloc[0]
    q = mrsched("run", "--tasks", "15", "--seed", "1", "--set", "task.arrival_rate_per_s=0.03", "--set",
                "task.load_time_s=9", "--format", "json", "--out", "r", cwd=tmp_path)
    assert q.returncode == 0, q.stderr
    assert json.loads(q.stdout)["completion_s"] == pytest.approx(one.completion_s)


@pytest.mark.parametrize("args, needle", [
    (["--sweep", "task.arrival_rate_per_s=0.02,-1"], "--sweep task.arrival_rate_per_s=-1: must be > 0"),
    (["--sweep", "task.lod_time_s=1,2"], "unknown field 'lod_time_s' (did you mean load_time_s?)"),
    (["--sweep", "task.load_time_s=1,,2"], "empty value"),
    (["--sweep", "task.load_time_s=1,1"], "given twice"),
    (["--sweep", "task.load_time_s=1", "--sweep", "task.load_time_s=2"], "swept twice"),
    (["--set", "task.arrival_rat=1"], "did you mean arrival_rate_per_s"),
])
def test_bad_sweep_is_one_line_exit_2(tmp_path, args, needle):
    p = mrsched("bench", "--planners", "astar", "--seeds", "0", "--tasks", "5", *args, "--out", "b", cwd=tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert len(p.stderr.strip().splitlines()) == 1 and needle in p.stderr, p.stderr
    assert list(tmp_path.iterdir()) == []


def test_bench_out_under_a_file_is_refused_before_any_run(tmp_path):
    (tmp_path / "afile").write_text("keep me")
    p = mrsched("bench", "--planners", "astar", "--schedulers", "fcfs", "--seeds", "0", "--tasks", "5",
                "--out", "afile/sub", cwd=tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "--out afile/sub" in p.stderr and "runs" not in p.stderr
    assert (tmp_path / "afile").read_text() == "keep me" and [f.name for f in tmp_path.iterdir()] == ["afile"]


def test_bench_truth_and_demand_shift_follow_set():
    from mrsched.bench.report import _shift_after, truth_frame

    t = truth_frame("paper-shift", 60, {"task.shift.after_tasks": 50})
    p1 = dict(zip(t[t.group == 1].task, t[t.group == 1].p, strict=True))
    assert p1[49] == 0.30 and p1[50] == 0.05
    assert _shift_after("paper-shift", {"task.shift.after_tasks": 50}) == 50
    assert _shift_after("paper-shift") == 100


def test_scenario_show_and_export_take_set(tmp_path):
    p = mrsched("scenario", "export", "paper", "--set", "task.load_time_s=9", "--out", "p.toml", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "load_time_s = 9  #" in (tmp_path / "p.toml").read_text()
    p = mrsched("scenario", "show", "paper", "--set", "task.arrival_rate_per_s=0.01", cwd=tmp_path)
    assert p.returncode == 0 and "arrival rate 0.01 tasks/s" in p.stdout, p.stderr
    p = mrsched("scenario", "export", "paper", "--set", "task.lod_time_s=9", "--out", "q.toml", cwd=tmp_path)
    assert p.returncode == 2 and "did you mean load_time_s" in p.stderr and not (tmp_path / "q.toml").exists()


def test_run_json_records_the_allocator_and_replays(tmp_path):
    p = mrsched("run", "--tasks", "15", "--allocator", "demand", "--set", "task.load_time_s=7", "--out", "a",
                cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    rec = json.loads((tmp_path / "a" / "run.json").read_text())
    assert rec["allocator"] == "demand" and rec["overrides"] == {"task.load_time_s": 7}
    p = mrsched("run", "--replay", "a", "--out", "b", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "a" / "tasks.csv").read_bytes() == (tmp_path / "b" / "tasks.csv").read_bytes()


def test_run_explains_fault_metrics_only_when_something_went_wrong(tmp_path):
    p = mrsched("run", "--tasks", "15", "--set", "execution.delay_prob=0.2", "--out", "a", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "delayed moves" in p.stdout and "moves that failed by chance" in p.stdout and "tasks lost" in p.stdout
    p = mrsched("run", "--tasks", "15", "--out", "b", cwd=tmp_path)
    assert p.returncode == 0 and "delayed moves" not in p.stdout


def test_bench_writes_grid_json_and_refuses_absurd_grids(tmp_path):
    p = mrsched("bench", "--planners", "astar", "--schedulers", "fcfs", "--seeds", "0", "--tasks", "5",
                "--set", "task.load_time_s=6", "--sweep", "task.service_time_s=50,60", "--out", "b", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    g = json.loads((tmp_path / "b" / "grid.json").read_text())
    assert g["overrides"] == {"task.load_time_s": 6} and g["sweep"] == {"task.service_time_s": [50, 60]}
    assert g["planners"] == ["astar"] and g["schedulers"] == ["fcfs"] and g["seeds"] == [0] and g["tasks"] == 5
    for args, needle in ((["--seeds", "0-99999999"], "more than 100,000 seeds"),
                         (["--seeds", "0-99999", "--sweep", "task.load_time_s=1,2,3,4,5,6,7,8,9,10,11"],
                          "runs (planners × schedulers × sweep values × seeds); at most")):
        q = mrsched("bench", "--planners", "astar", "--schedulers", "fcfs", "--tasks", "5", *args, "--out", "c",
                    cwd=tmp_path)
        assert q.returncode == 2 and needle in q.stderr and len(q.stderr.strip().splitlines()) == 1, q.stderr
    assert not (tmp_path / "c").exists()
