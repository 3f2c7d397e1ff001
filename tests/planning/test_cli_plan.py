"""``python -m mrsched plan``: the JSON contract, the visualiser output, and one-line input errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mrsched.planning.conflicts import validate
from mrsched.world.movingai import read_map, read_scen

DATA = Path(__file__).resolve().parents[1] / "data" / "movingai"

MAP = DATA / "random-32-32-20.map"
SCEN = DATA / "random-32-32-20-random-1.scen"


def mrsched(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("planner", ["prioritized", "cbs", "ecbs"])
def test_plan_json_contract(planner, tmp_path):
    out = tmp_path / "paths.txt"
    w = ["--w", "1.5"] if planner == "ecbs" else []
    p = mrsched("plan", "--map", str(MAP), "--scen", str(SCEN), "--agents", "12", "--planner", planner,
                *w, "--time-limit", "30", "--json", "--out", str(out))
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    for key in ("status", "sum_of_costs", "makespan", "lower_bound", "runtime_s", "high_level_expanded",
                "low_level_expanded", "paths"):
        assert key in doc
    assert doc["status"] == "solved" and doc["valid"] is True
    grid = read_map(MAP)
    entries = read_scen(SCEN, grid, 12)
    paths = [[grid.cell(y, x) for x, y in p] for p in doc["paths"]]
    assert validate(grid, [e.start for e in entries], [e.goal for e in entries], paths) == []
    assert doc["sum_of_costs"] == sum(len(p) - 1 for p in paths)
    assert doc["makespan"] == max(len(p) - 1 for p in paths)
    assert doc["paths"][0][0] == list(grid.xy(entries[0].start))
    if planner == "cbs":
        assert doc["lower_bound"] == doc["sum_of_costs"]
    if planner == "ecbs":
        assert doc["lower_bound"] <= doc["sum_of_costs"] <= 1.5 * doc["lower_bound"]
    lines = out.read_text().splitlines()
    assert len(lines) == doc["makespan"] + 1 and lines[0].startswith("0:(")
    assert lines[0].count("(") == 12


def test_plan_readable_summary():
    p = mrsched("plan", "--map", str(MAP), "--scen", str(SCEN), "--agents", "5", "--planner", "cbs")
    assert p.returncode == 0, p.stderr
    assert "sum_of_costs" in p.stdout and "solved" in p.stdout


@pytest.mark.parametrize("args,msg", [
    (["--map", "/nonexistent.map", "--scen", str(SCEN)], "cannot read map"),
    (["--map", str(MAP), "--scen", "/nonexistent.scen"], "cannot read scenario"),
    (["--map", str(MAP), "--scen", str(SCEN), "--agents", "100000"], "asked for 100000 agents"),
    (["--map", str(MAP), "--scen", str(SCEN), "--planner", "bogus"], "--planner: unknown one-shot solver 'bogus'"),
    (["--map", str(MAP), "--scen", str(SCEN), "--w", "0.5", "--planner", "ecbs"], "--w"),
    (["--map", str(MAP), "--scen", str(SCEN), "--w", "1.5", "--planner", "cbs"],
     "--w: one-shot solver 'cbs' takes no option 'w'"),
    (["--map", str(MAP), "--scen", str(SCEN), "--planner", "astar"], "one-shot prioritized planning is 'prioritized'"),
    (["--map", str(SCEN), "--scen", str(SCEN)], "malformed header"),
])
def test_plan_bad_input_is_one_line_exit_2(args, msg):
    p = mrsched("plan", *args)
    assert p.returncode == 2
    assert msg in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_plan_exits_non_zero_when_it_found_no_plan(tmp_path):
    """Exit 3: proved infeasible (two agents swap through a one-cell corridor); 4: a limit ran out first."""
    corridor = tmp_path / "c.map"
    corridor.write_text("type octile\nheight 1\nwidth 3\nmap\n...\n")
    swap = tmp_path / "c.scen"
    swap.write_text("version 1\n0\tc.map\t3\t1\t0\t0\t2\t0\t2\n0\tc.map\t3\t1\t2\t0\t0\t0\t2\n")
    p = mrsched("plan", "--map", str(corridor), "--scen", str(swap), "--planner", "cbs", "--json")
    assert p.returncode == 3, p.stderr
    assert json.loads(p.stdout)["status"] == "infeasible"
    p = mrsched("plan", "--map", str(MAP), "--scen", str(SCEN), "--agents", "60", "--planner", "cbs",
                "--max-nodes", "1", "--json")
    assert p.returncode == 4, p.stderr
    assert json.loads(p.stdout)["status"] in ("node_budget", "timeout")
