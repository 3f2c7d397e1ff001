"""``python -m mrsched run`` / ``scenario``: round trip, determinism, and one-line errors for bad input."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w

from mrsched.world.builtin import paper_scenario
from mrsched.world.scenario import scenario_to_dict


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    """``mrsched run`` saves under ./runs/ by default: keep that out of the work tree."""
    monkeypatch.chdir(tmp_path)


def mrsched(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def test_run_writes_tasks_and_summary(tmp_path):
    out = tmp_path / "run"
    p = mrsched("run", "--scenario", "paper", "--planner", "astar", "--scheduler", "fcfs", "--tasks", "40",
                "--seed", "0", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "Σ waiting" in p.stdout
    summary = json.loads((out / "summary.json").read_text())
    for key in ("tasks", "completion_s", "waiting_s", "dapi", "makespan_s", "throughput_per_h", "collisions",
                "seed", "planner", "scheduler", "scenario"):
        assert key in summary
    assert summary["tasks"] == 40 and summary["planner"] == "astar" and summary["scheduler"] == "fcfs"
    rows = list(csv.DictReader((out / "tasks.csv").open()))
    assert len(rows) == 40
    for col in ("created_s", "allocated_s", "pickup_arrival_s", "drop_arrival_s", "transfer_start_s",
                "transfer_end_s", "robot", "group", "pickup", "drop", "waiting_s", "completion_s"):
        assert col in rows[0]
    assert sum(float(r["waiting_s"]) for r in rows) == pytest.approx(summary["waiting_s"], abs=0.01)


def test_json_summary_on_stdout():
    p = mrsched("run", "--tasks", "20", "--seed", "2", "--scheduler", "darts", "--format", "json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["tasks"] == 20 and s["scheduler"] == "darts" and s["seed"] == 2


def test_same_seed_gives_byte_identical_tasks_csv(tmp_path):
    for name in ("a", "b"):
        p = mrsched("run", "--tasks", "60", "--seed", "5", "--scheduler", "darts", "--out", str(tmp_path / name))
        assert p.returncode == 0, p.stderr
    assert (tmp_path / "a" / "tasks.csv").read_bytes() == (tmp_path / "b" / "tasks.csv").read_bytes()


def test_scenario_show_and_check(tmp_path):
    p = mrsched("scenario", "show", "paper")
    assert p.returncode == 0 and "P5" in p.stdout and "0.500" in p.stdout
    f = tmp_path / "paper.toml"
    assert mrsched("scenario", "export", "paper", "--out", str(f)).returncode == 0
    p = mrsched("scenario", "check", str(f))
    assert p.returncode == 0 and p.stdout.startswith("ok"), p.stderr
    p = mrsched("run", "--scenario", str(f), "--tasks", "10", "--format", "json")
    assert p.returncode == 0, p.stderr


# --- bad input: one line, exit 2, no traceback, nothing written ---------------------------------------------
def _scenario_file(tmp_path: Path, mutate) -> Path:
    data = scenario_to_dict(paper_scenario())
    mutate(data)
    f = tmp_path / "bad.toml"
    f.write_text(tomli_w.dumps(data))
    return f


def _set(path, value):
    def mutate(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return mutate


def _wall_at_first_loading_cell(d):
    x, y = d["pickups"][0]["cells"][0]
    row = d["map"]["rows"][y]
    d["map"]["rows"][y] = row[:x] + "@" + row[x + 1:]


def _wall_around_bay(d):
    # Close off drop point D3's bay: wall the aisle column in front of it along the bay's rows.
    for x, y in d["drops"][2]["bay"]:
        row = d["map"]["rows"][y]
        d["map"]["rows"][y] = row[: x - 1] + "@" + row[x:]
    ys = [y for _, y in d["drops"][2]["bay"]]
    x = d["drops"][2]["bay"][0][0]
    for y in (min(ys) - 1, max(ys) + 1):
        row = d["map"]["rows"][y]
        d["map"]["rows"][y] = row[:x] + "@" + row[x + 1:]


BAD_SCENARIOS = {
    "p_sum": (_set(["task", "p"], [0.3, 0.1, 0.05, 0.05, 0.4]), "sum to 0.9"),
    "drop_row_sum": (_set(["task", "drop_table", 2], [0.1, 0.8, 0.2]), "drop_table[2]"),
    "on_obstacle": (_wall_at_first_loading_cell, "obstacle"),
    "unreachable": (_wall_around_bay, "unreachable"),
    "empty_group": (_set(["groups", 2, "parking"], []), "no robots"),
    "malformed_map": (_set(["map", "rows", 3], "..x.."), "map"),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENARIOS))
def test_bad_scenario_is_one_line_exit_2(tmp_path, case):
    mutate, needle = BAD_SCENARIOS[case]
    f = _scenario_file(tmp_path, mutate)
    p = mrsched("scenario", "check", str(f))
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert needle in lines[0], lines[0]
    out = tmp_path / "out"
    p = mrsched("run", "--scenario", str(f), "--tasks", "5", "--out", str(out))
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_malformed_movingai_map_file(tmp_path):
    (tmp_path / "broken.map").write_text("type octile\nheight 3\nwidth 4\nmap\n....\n..\n....\n")
    data = scenario_to_dict(paper_scenario())
    data["map"] = {"file": "broken.map"}
    f = tmp_path / "s.toml"
    f.write_text(tomli_w.dumps(data))
    p = mrsched("scenario", "check", str(f))
    assert p.returncode == 2 and "row 1 has 2 cells" in p.stderr and len(p.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("args, needle", [
    (["--planner", "dijkstra"], "--planner: unknown lifelong planner 'dijkstra'"),
    (["--scheduler", "lifo"], "lifo"),
    (["--tasks", "0"], "--tasks"),
    (["--scenario", "nowhere"], "unknown scenario"),
    (["--format", "xml"], "--format"),
    (["--tasks", "abc"], "--tasks"),
    (["--bogus"], "--bogus"),
    (["--planner", "ecbs", "--w", "0.5"], "--w"),
    (["--time-limit", "0"], "--time-limit"),
    (["--scheduler", "darts:discount"], "darts:discount"),
])
def test_bad_run_options_are_one_line_exit_2(tmp_path, args, needle):
    out = tmp_path / "out"
    p = mrsched("run", *args, "--out", str(out))
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr, p.stderr
    assert needle in p.stderr
    assert not out.exists()


def test_unknown_command_is_one_line_exit_2():
    p = mrsched("nosuchcmd")
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "nosuchcmd" in p.stderr


def test_out_that_is_a_file_fails_before_running(tmp_path):
    f = tmp_path / "file"
    f.write_text("keep me")
    p = mrsched("run", "--tasks", "5", "--out", str(f))
    assert p.returncode == 2 and "not a directory" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert f.read_text() == "keep me"


def test_run_takes_scheduler_options_like_bench():
    p = mrsched("run", "--tasks", "15", "--scheduler", "darts:discount=0.95", "--format", "json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["scheduler"] == "darts"


def test_fractional_service_time_is_refused(tmp_path):
    f = _scenario_file(tmp_path, _set(["task", "service_time_s"], 55.5))
    p = mrsched("scenario", "check", str(f))
    assert p.returncode == 2 and "task.service_time_s" in p.stderr and "55.5" in p.stderr
