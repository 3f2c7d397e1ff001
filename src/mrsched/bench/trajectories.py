"""Robots' trajectories on the warehouse map, as in the paper's Figure 6: a PNG, or an animated GIF.

Reads a run directory written by ``mrsched run --trace`` (trace.parquet and run.json, whose scenario and
overrides rebuild the map). Each robot's path over the chosen window is a line in its group's colour, from a
hollow circle (where it was at the start) to a filled dot labelled with its name (where it is at the end).
A kinematic run's trace has continuous poses (``x_m``, ``y_m``, ``theta``): its paths are drawn through them,
in cell units (metres / ``cell_m``), and the end dot gets a tick showing the robot's heading.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from mrsched.errors import InputError  # noqa: E402

#: One colour per group Ψ1..Ψk (matplotlib's tab10, in order); tests look for these in the PNG.
GROUP_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                 "#bcbd22", "#17becf")
FLOOR, WALL, BAY, BASE, LOADING = "#ffffff", "#4d4d4d", "#e6e6e6", "#08306b", "#fff2cc"
MAX_GIF_FRAMES = 100


def parse_robots(text: str | None, n_robots: int) -> list[int]:
    """``"1,3,15-20"`` or ``"M1,M3"`` (1-based robot names) → sorted 0-based ids; all robots when None."""
    if text is None or not str(text).strip():
        return list(range(n_robots))
    out: set[int] = set()
    for part in str(text).split(","):
        m = re.fullmatch(r"\s*[Mm]?(\d+)\s*(?:-\s*[Mm]?(\d+)\s*)?", part)
        if m is None:
            raise InputError(f"bad robot or range {part.strip()!r}; use e.g. 1,3,15-20 or M1,M3", where="--robots")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) else lo
        if not 1 <= lo <= hi <= n_robots:
            raise InputError(f"robots are M1..M{n_robots}, got {part.strip()!r}", where="--robots")
        out.update(range(lo - 1, hi))
    return sorted(out)


def window(trace: pd.DataFrame, t_from: float | None, t_to: float | None) -> tuple[int, int]:
    """The recorded seconds [from, to] to draw, checked against the trace."""
    first, last = int(trace["t"].min()), int(trace["t"].max())
    lo = first if t_from is None else int(math.floor(t_from))
    hi = last if t_to is None else int(math.ceil(t_to))
    if not first <= lo <= last:
        raise InputError(f"must be within the trace's {first}..{last} s, got {t_from}", where="--from")
    if not first <= hi <= last:
        raise InputError(f"must be within the trace's {first}..{last} s, got {t_to}", where="--to")
    if hi <= lo:
        raise InputError(f"must be after --from ({lo} s), got {hi}", where="--to")
    return lo, hi


def _map_image(sc) -> np.ndarray:
    """RGB image of the map: floor, walls and shelves, bays, fixed-base robots, loading cells."""
    from matplotlib.colors import to_rgb

    g = sc.grid
    img = np.empty((g.height, g.width, 3))
    free = np.asarray(g.free).reshape(g.height, g.width)
    img[free] = to_rgb(FLOOR)
    img[~free] = to_rgb(WALL)
    for cells, colour in ([c for d in sc.drops for c in d.bay], BAY), ([c for p in sc.pickups for c in p.cells],
                                                                          LOADING):
        for c in cells:
            r, col = divmod(c, g.width)
            img[r, col] = to_rgb(colour)
    for d in sc.drops:
        for c in d.base:
            r, col = divmod(c, g.width)
            img[r, col] = to_rgb(BASE)
    return img


def _axes(sc, title: str):
    g = sc.grid
    scale = 0.32
    fig, ax = plt.subplots(figsize=(max(4.0, g.width * scale), max(4.0, g.height * scale) + 0.6), dpi=100)
    ax.imshow(_map_image(sc), origin="upper", interpolation="nearest",
              extent=(-0.5, g.width - 0.5, g.height - 0.5, -0.5))
    for p in sc.pickups:
        r, c = divmod(p.cells[0], g.width)
        ax.text(c + 0.9, r - 0.2, p.name, fontsize=8, color="black", va="bottom")
    for d in sc.drops:
        r, c = divmod(d.bay[0], g.width)
        ax.text(c - 0.9, r - 0.2, d.name, fontsize=8, color="black", ha="right", va="bottom")
    ax.set_xlim(-0.5, g.width - 0.5)
    ax.set_ylim(g.height - 0.5, -0.5)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)
    return fig, ax


def _legend(ax, groups: Sequence[int], names: Sequence[str]) -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([0], [0], color=GROUP_COLOURS[g % len(GROUP_COLOURS)], lw=2, label=names[g]) for g in groups]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=min(5, len(handles)),
              fontsize=7, frameon=False)


def _xy(path: pd.DataFrame, sc) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """A robot's drawn positions in cell units: its continuous pose when the trace has one, else its cells;
    and its headings (None for a grid trace)."""
    if "x_m" in path.columns:
        cell_m = sc.execution.kinematics.cell_m
        return (path["x_m"].to_numpy() / cell_m, path["y_m"].to_numpy() / cell_m, path["theta"].to_numpy())
    return path["x"].to_numpy().astype(float), path["y"].to_numpy().astype(float), None


def plot_trajectories(trace: pd.DataFrame, sc, out: Path, robots: Sequence[int], t_from: int, t_to: int) -> Path:
    """trajectories.png: each robot's cells from ``t_from`` to ``t_to`` on the map."""
    sub = trace[(trace["t"] >= t_from) & (trace["t"] <= t_to) & trace["robot"].isin(list(robots))]
    fig, ax = _axes(sc, f"Trajectories of {len(robots)} robots, t = {t_from}–{t_to} s")
    groups = sorted({int(g) for g in sub["group"]})
    for robot, path in sub.sort_values("t").groupby("robot", sort=True):
        colour = GROUP_COLOURS[int(path["group"].iloc[0]) % len(GROUP_COLOURS)]
        px, py, theta = _xy(path, sc)
        shift = 0.0 if theta is not None else ((int(robot) % 5) - 2) * 0.07  # grid: robots of one aisle apart
        x, y = px + shift, py + shift
        ax.plot(x, y, "-", color=colour, lw=2.2 if theta is None else 1.4, solid_capstyle="round")
        ax.plot(x[0], y[0], "o", mfc="none", mec=colour, ms=7, mew=1.6)
        ax.plot(x[-1], y[-1], "o", color=colour, ms=7)
        if theta is not None:  # the heading at the end
            ax.plot([x[-1], x[-1] + 0.6 * math.cos(theta[-1])], [y[-1], y[-1] + 0.6 * math.sin(theta[-1])], "-",
                    color="black", lw=1.2)
        ax.text(x[-1] + 0.35, y[-1] - 0.35, f"M{int(robot) + 1}", fontsize=7, color="black")
    _legend(ax, groups, [g.name for g in sc.groups])
    fig.tight_layout()
    path = Path(out)
    fig.savefig(path)
    plt.close(fig)
    return path


def animate_trajectories(trace: pd.DataFrame, sc, out: Path, robots: Sequence[int], t_from: int, t_to: int,
                         tail_s: int = 30) -> Path:
    """trajectories.gif: the robots moving over [t_from, t_to], each with its last ``tail_s`` seconds of path."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    sub = trace[(trace["t"] >= t_from) & (trace["t"] <= t_to) & trace["robot"].isin(list(robots))]
    step = max(1, math.ceil((t_to - t_from) / MAX_GIF_FRAMES))
    times = list(range(t_from, t_to + 1, step))
    fig, ax = _axes(sc, "")
    by_robot = {int(r): p.sort_values("t") for r, p in sub.groupby("robot")}
    drawn = {r: _xy(p, sc) for r, p in by_robot.items()}
    artists = {}
    for r, p in by_robot.items():
        colour = GROUP_COLOURS[int(p["group"].iloc[0]) % len(GROUP_COLOURS)]
        (line,) = ax.plot([], [], "-", color=colour, lw=2, alpha=0.7)
        (dot,) = ax.plot([], [], "o", color=colour, ms=7)
        artists[r] = (line, dot)
    _legend(ax, sorted({int(g) for g in sub["group"]}), [g.name for g in sc.groups])

    def draw(t: int):
        for r, p in by_robot.items():
            ts = p["t"].to_numpy()
            keep = (ts <= t) & (ts >= t - tail_s)
            x, y, _ = drawn[r]
            line, dot = artists[r]
            line.set_data(x[keep], y[keep])
            if keep.any():
                dot.set_data([x[keep][-1]], [y[keep][-1]])
        ax.set_title(f"t = {t} s", fontsize=9)
        return [a for pair in artists.values() for a in pair]

    anim = FuncAnimation(fig, draw, frames=times, blit=False)
    path = Path(out)
    anim.save(path, writer=PillowWriter(fps=10), dpi=60)
    plt.close(fig)
    return path
