"""``mrsched run --trace`` and ``mrsched plot trajectories``: the trace agrees with tasks.csv; the PNG is a map
with the chosen robots' paths on it (the paper's Figure 6)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from mrsched.bench.trajectories import GROUP_COLOURS
from mrsched.world.builtin import paper_scenario


def mrsched(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def traced(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("traced") / "run"
    p = mrsched("run", "--scheduler", "darts", "--tasks", "30", "--seed", "3", "--trace", "--out", str(out))
    assert p.returncode == 0, p.stderr
    return out


def test_trace_matches_tasks_csv(traced):
    trace = pd.read_parquet(traced / "trace.parquet")
    tasks = pd.read_csv(traced / "tasks.csv")
    sc = paper_scenario()
    g = sc.grid
    n = len(sc.robot_groups())
    assert set(trace.columns) >= {"t", "robot", "group", "x", "y", "state", "task"}
    assert (trace.groupby("t")["robot"].nunique() == n).all()  # every robot, every second
    assert trace["t"].min() == 0 and trace["t"].max() >= tasks["transfer_end_s"].max() - 1
    at = trace.set_index(["t", "robot"])
    rank: dict[int, int] = {}
    for r, grp in enumerate(sc.robot_groups()):
        rank[r] = sum(1 for q in range(r) if sc.robot_groups()[q] == grp)
    for row in tasks.itertuples():
        r = int(row.robot)
        load_cell = sc.pickups[row.group - 1].cells[rank[r]]
        here = at.loc[(int(row.loaded_s), r)]
        assert g.cell(int(here.y), int(here.x)) == load_cell, f"task {row.id}: robot M{r + 1} not at its pickup"
        arrived = at.loc[(int(row.pickup_arrival_s), r)]
        assert g.cell(int(arrived.y), int(arrived.x)) == load_cell
        assert at.loc[(int(row.pickup_arrival_s) + 1, r)].state == "loading"  # rows hold the state a second starts in
        bay = at.loc[(int(row.drop_arrival_s), r)]
        drop = sc.drops[int(row.drop[1:]) - 1]
        assert g.cell(int(bay.y), int(bay.x)) in drop.bay, f"task {row.id}: robot M{r + 1} not in {drop.name}'s bay"
        assert at.loc[(int(row.transfer_start_s), r)].task == row.id
    # between two seconds a robot moves at most one cell
    for _, path in trace.sort_values("t").groupby("robot"):
        steps = np.abs(np.diff(path["x"].to_numpy().astype(int))) + np.abs(np.diff(path["y"].to_numpy().astype(int)))
        assert steps.max() <= 1


def _colour_pixels(png: Path, hex_colour: str) -> int:
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    rgb = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])
    return int((np.abs(img - rgb).sum(axis=2) < 40).sum())


def test_plot_trajectories_draws_the_chosen_robots_on_the_map(traced, tmp_path):
    # M1 (Ψ1) alone over the whole run, then M15–M20 (Ψ5)
    one = tmp_path / "m1.png"
    p = mrsched("plot", "trajectories", str(traced), "--robots", "M1", "--out", str(one))
    assert p.returncode == 0, p.stderr
    five = tmp_path / "psi5.png"
    p = mrsched("plot", "trajectories", str(traced), "--robots", "15-20", "--from", "0", "--to", "900",
                "--out", str(five))
    assert p.returncode == 0, p.stderr
    sc = paper_scenario()
    for png in (one, five):
        img = Image.open(png)
        assert img.format == "PNG"
        w, h = img.size
        assert w >= 400 and h >= 400
        assert abs(w / h - sc.grid.width / sc.grid.height) < 0.25  # the map's shape
        assert _colour_pixels(png, "#4d4d4d") > 0.05 * w * h  # walls and shelves are drawn
    psi1, psi5 = GROUP_COLOURS[0], GROUP_COLOURS[4]
    assert _colour_pixels(one, psi1) > 200 and _colour_pixels(one, psi5) < 20
    assert _colour_pixels(five, psi5) > 200 and _colour_pixels(five, psi1) < 20


def test_plot_refuses_bad_input_with_one_line(traced, tmp_path):
    p = mrsched("plot", "trajectories", str(tmp_path))
    assert p.returncode == 2 and "trace.parquet" in p.stderr and "Traceback" not in p.stderr
    p = mrsched("plot", "trajectories", str(traced), "--robots", "M21")
    assert p.returncode == 2 and "--robots" in p.stderr
    p = mrsched("plot", "trajectories", str(traced), "--from", "50", "--to", "10")
    assert p.returncode == 2 and "--to" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_plot_writes_an_animated_gif(traced, tmp_path):
    png = tmp_path / "anim.png"
    p = mrsched("plot", "trajectories", str(traced), "--robots", "1-4", "--from", "0", "--to", "120", "--gif",
                "--out", str(png))
    assert p.returncode == 0, p.stderr
    gif = Image.open(png.with_suffix(".gif"))
    assert gif.format == "GIF" and gif.n_frames > 10
