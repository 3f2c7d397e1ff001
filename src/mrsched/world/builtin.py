"""Built-in scenarios: ``paper`` (docs/design.md §1) and ``paper-shift`` (its demand changes half-way).

The ``paper`` warehouse is drawn here in code so its geometry is explicit: pickup points P1..P5 in order down
the west side, drop points D1..D3 down the east side (fixed-base robot on the wall, waiting bay in reach),
shelf blocks with aisles between, and one parking pocket per robot on the north and south walls.
The size and arrival rate were calibrated once against the paper's FCFS + A* averages (docs/calibration.md).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from mrsched.errors import InputError
from mrsched.world.grid import Grid
from mrsched.world.scenario import DemandShift, DropPoint, Group, PickupPoint, Scenario

PAPER_P = (0.30, 0.10, 0.05, 0.05, 0.50)
PAPER_DROP_TABLE = (
    (0.750, 0.125, 0.125),
    (0.800, 0.100, 0.100),
    (0.100, 0.800, 0.100),
    (0.100, 0.800, 0.100),
    (0.500, 0.250, 0.250),
)
PAPER_GROUP_SIZES = (4, 4, 3, 3, 6)
# Calibrated operating point (docs/calibration.md): FCFS + A* over 200 tasks ≈ the paper's averages.
PAPER_ARRIVAL_RATE = 0.0285
PAPER_WIDTH = 26
PAPER_HEIGHT = 28
BAY_CELLS = 6
SHIFT_P = (0.05, 0.50, 0.05, 0.10, 0.30)


def paper_layout(width: int, height: int) -> tuple[list[str], dict]:
    """Text rows of the paper warehouse plus the station cells as (row, col) lists.

    Legend: ``@`` wall/shelf, ``.`` floor; stations are returned separately.
    """
    h, w = height, width
    grid = [["." for _ in range(w)] for _ in range(h)]

    def block(r: int, c: int) -> None:
        grid[r][c] = "@"

    # North and south walls hold the parking pockets (one free cell each, walls between).
    parking_top = list(range(3, w - 3, 2))[:10]
    parking_bottom = list(range(3, w - 3, 2))[:10]
    for c in range(w):
        if c not in parking_top:
            block(0, c)
        if c not in parking_bottom:
            block(h - 1, c)
    # West side: pickup shelves (col 0) with loading cells (col 1) in docks; col 1 is wall between docks.
    docks, r = [], 2
    for size in PAPER_GROUP_SIZES:
        docks.append(list(range(r, r + size)))
        r += size + 1
    if r - 1 > h - 2:
        raise InputError(f"map height {h} too small for the pickup docks")
    dock_rows = {rr for d in docks for rr in d}
    for rr in range(1, h - 1):
        block(rr, 0)
        if rr not in dock_rows:
            block(rr, 1)
    # East side: fixed-base robots (col w-1) with their bays (col w-2); wall elsewhere.
    n_drops = 3
    span = (h - 4) // n_drops
    drops = []
    for j in range(n_drops):
        top = 2 + j * span + (span - BAY_CELLS) // 2
        drops.append(list(range(top, top + BAY_CELLS)))
    bay_rows = {rr for d in drops for rr in d}
    for rr in range(1, h - 1):
        block(rr, w - 1)
        if rr not in bay_rows:
            block(rr, w - 2)
    # Middle: shelf bands two rows high, aisles between; 2-wide cross aisles between shelf columns.
    lo, hi = 5, w - 6  # inclusive shelf column range, leaving wide main aisles on both sides
    shelf_cols = [c for c in range(lo, hi + 1) if (c - lo) % 8 < 6]
    for rr in range(3, h - 4):
        if (rr - 3) % 3 < 2:
            for c in shelf_cols:
                block(rr, c)
    stations = {
        "pickups": [[(rr, 1) for rr in d] for d in docks],
        "pickup_shelves": [[(rr, 0) for rr in d] for d in docks],
        "drops": [[(rr, w - 2) for rr in d] for d in drops],
        "bases": [[(rr, w - 1) for rr in d] for d in drops],
        "parking": [(0, c) for c in parking_top] + [(h - 1, c) for c in parking_bottom],
    }
    return ["".join(row) for row in grid], stations


def paper_scenario(arrival_rate_per_s: float = PAPER_ARRIVAL_RATE) -> Scenario:
    """The paper's warehouse: 20 robots in groups of 4, 4, 3, 3, 6; P1..P5; D1..D3; 55 s transfers."""
    rows, st = paper_layout(PAPER_WIDTH, PAPER_HEIGHT)
    grid = Grid.from_lines(rows)
    cell = grid.cell
    parking = [cell(r, c) for r, c in st["parking"]]
    groups, k = [], 0
    for i, size in enumerate(PAPER_GROUP_SIZES):
        groups.append(Group(f"Ψ{i + 1}", parking[k : k + size]))
        k += size
    pickups = [
        PickupPoint(f"P{i + 1}", [cell(r, c) for r, c in cells], [cell(r, c) for r, c in shelf])
        for i, (cells, shelf) in enumerate(zip(st["pickups"], st["pickup_shelves"], strict=True))
    ]
    drops = [
        DropPoint(f"D{j + 1}", [cell(r, c) for r, c in base], [cell(r, c) for r, c in bay])
        for j, (bay, base) in enumerate(zip(st["drops"], st["bases"], strict=True))
    ]
    sc = Scenario(
        name="paper",
        grid=grid,
        pickups=pickups,
        drops=drops,
        groups=groups,
        p=PAPER_P,
        drop_table=PAPER_DROP_TABLE,
        arrival_rate_per_s=arrival_rate_per_s,
        description="The paper's warehouse (docs/design.md §1): 20 robots, 5 groups, P1..P5 west, D1..D3 east.",
    )
    sc.validate("paper")
    return sc


def paper_shift_scenario() -> Scenario:
    """``paper`` whose pickup probabilities change after 100 tasks: a test of the discounted bandit."""
    sc = paper_scenario()
    sc.name = "paper-shift"
    sc.shift = DemandShift(after_tasks=100, p=SHIFT_P)
    sc.description = f"paper, but from task 100 on p = {list(SHIFT_P)} (non-stationary demand)."
    sc.validate("paper-shift")
    return sc


BUILTIN: dict[str, Callable[[], Scenario]] = {"paper": paper_scenario, "paper-shift": paper_shift_scenario}


def load_scenario(name_or_path: str, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """A built-in scenario by name, or a TOML scenario file by path, with ``--set`` style field overrides.

    With overrides, a built-in scenario is turned into its TOML-shaped dict first, so that an override of a
    built-in goes through the same parsing and validation as one of a file (mrsched.world.overrides).
    """
    if overrides:
        from mrsched.world.overrides import scenario_with_overrides

        return scenario_with_overrides(name_or_path, overrides)
    if name_or_path in BUILTIN:
        return BUILTIN[name_or_path]()
    if name_or_path.endswith(".toml"):
        from mrsched.world.scenario import load_scenario_file

        return load_scenario_file(name_or_path)
    raise unknown_scenario(name_or_path)


def unknown_scenario(name: str) -> InputError:
    return InputError(f"unknown scenario {name!r}; built-in: {', '.join(BUILTIN)}, or a .toml file",
                      where="--scenario")
