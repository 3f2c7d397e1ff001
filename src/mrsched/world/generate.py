"""Scenario generator: stations, parking, groups and demand for any MovingAI map (docs/design.md §1).

The generator keeps one invariant while it places cells: the *through space* (free cells that are no station
and no parking cell) stays 4-connected, and every placed cell keeps a through-space neighbour. A cell is only
taken when removing it is a local "simple point" of the through space (its through neighbours stay connected
inside its 3×3 box), which is sufficient for global connectivity, so no station or parked robot ever cuts an
aisle. Sites are spread by farthest-point sampling over grid distances. The arrival rate loads the busiest drop
point to the requested utilisation: ρ_j = λ · P(D_j) · service_time, P(D_j) = Σ_i p_i q_ij.
"""

from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mrsched.errors import InputError
from mrsched.types import Cell
from mrsched.world.grid import UNREACHABLE, Grid
from mrsched.world.movingai import read_map


@dataclass
class GenerateRequest:
    """What ``mrsched scenario generate`` asks for."""

    map_file: Path
    robots: int
    pickups: int
    drops: int
    bay: int = 3
    loading_cells: int | None = None  # per pickup point; default: one per robot of its group
    demand: str = "dirichlet"  # uniform | dirichlet | "0.3,0.1,..."
    drop_table: str | None = None  # "a,b;c,d" rows, or None to draw it like the demand
    utilisation: float = 0.8
    service_time_s: int = 55
    load_time_s: int = 5
    seed: int = 0
    hold: str = "at_pickup"  # at_pickup | queue (bay overflow into queue cells)
    queue_cells: int = 0  # queue cells per drop point when hold = "queue"
    load_by: str = "drop"  # drop: utilisation of the busiest drop point | fleet: of the mobile robots
    arrival: str = "poisson"  # poisson | closed (written as [task] arrival; the rate is then unused)


_BOX = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0)]


class _Placer:
    """The through space of a map and the simple-point test that keeps it connected."""

    def __init__(self, grid: Grid) -> None:
        self.g = grid
        n = grid.size
        # the largest 4-connected component of free cells is the warehouse floor
        comp = np.full(n, -1, dtype=np.int32)
        best, best_size = -1, 0
        for c in range(n):
            if grid.free[c] and comp[c] < 0:
                comp[c] = c
                dq, size = deque([c]), 0
                while dq:
                    u = dq.popleft()
                    size += 1
                    for v in grid.neighbors[u]:
                        if comp[v] < 0:
                            comp[v] = c
                            dq.append(v)
                if size > best_size:
                    best, best_size = c, size
        self.through = bytearray(n)
        for c in range(n):
            if comp[c] == best and best >= 0:
                self.through[c] = 1
        self.floor = best_size
        self.placed: set[Cell] = set()  # station and parking cells that must keep a through neighbour

    def _through_nbrs(self, c: Cell) -> list[Cell]:
        return [v for v in self.g.neighbors[c] if self.through[v]]

    def removable(self, c: Cell) -> bool:
        """Whether ``c`` can leave the through space without cutting it or stranding a placed cell."""
        g, th = self.g, self.through
        if not th[c]:
            return False
        n4 = self._through_nbrs(c)
        if not n4:
            return False
        for p in g.neighbors[c]:  # a placed neighbour must keep another way in
            if p in self.placed and not any(v != c and th[v] for v in g.neighbors[p]):
                return False
        r0, c0 = divmod(c, g.width)
        box = set()
        for dr, dc in _BOX:
            r, q = r0 + dr, c0 + dc
            if 0 <= r < g.height and 0 <= q < g.width and th[r * g.width + q]:
                box.add(r * g.width + q)
        seen = {n4[0]}
        dq = deque([n4[0]])
        while dq:
            u = dq.popleft()
            for v in g.neighbors[u]:
                if v in box and v not in seen:
                    seen.add(v)
                    dq.append(v)
        return all(v in seen for v in n4)

    def take(self, c: Cell, keep_access: bool = True) -> None:
        self.through[c] = 0
        if keep_access:
            self.placed.add(c)

    def near_wall(self, c: Cell) -> bool:
        return len(self.g.neighbors[c]) < 4 or any(not self.through[v] for v in self.g.neighbors[c])

    def grow(self, seeds: list[Cell], count: int, avoid: set[Cell], hug: bool = False) -> list[Cell]:
        """Take up to ``count`` removable through cells in BFS order from ``seeds`` (not in ``avoid``).

        ``hug``: only cells next to a wall or another placed cell, so pockets grow from the walls.
        """
        out: list[Cell] = []
        seen = set(seeds)
        dq = deque(seeds)
        while dq and len(out) < count:
            u = dq.popleft()
            if self.through[u] and u not in avoid and (not hug or self.near_wall(u)) and self.removable(u):
                self.take(u)
                out.append(u)
                # neighbours refused before may be acceptable now that this cell is placed
                dq.extend(v for v in self.g.neighbors[u] if v in seen and self.through[v] and v not in avoid)
            for v in self.g.neighbors[u]:
                if v not in seen and (self.through[v] or v in self.placed):
                    seen.add(v)
                    dq.append(v)
        return out

    def connected(self) -> bool:
        cells = [c for c in range(self.g.size) if self.through[c]]
        if not cells:
            return False
        seen = {cells[0]}
        dq = deque([cells[0]])
        while dq:
            u = dq.popleft()
            for v in self.g.neighbors[u]:
                if self.through[v] and v not in seen:
                    seen.add(v)
                    dq.append(v)
        return len(seen) == len(cells)


def _parse_probs(text: str, k: int, where: str) -> tuple[float, ...]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"expected comma-separated numbers, got {text!r}", where=where) from None
    if len(vals) != k:
        raise InputError(f"{len(vals)} values for {k} entries: {text!r}", where=where)
    if any(not math.isfinite(v) or v < 0 for v in vals) or abs(sum(vals) - 1.0) > 1e-6:
        raise InputError(f"must be non-negative and sum to 1, got {text!r}", where=where)
    return tuple(vals)


def _rounded(v: np.ndarray) -> tuple[float, ...]:
    """Probabilities rounded to 4 decimals that still sum to 1 (the largest entry absorbs the rest)."""
    r = [round(float(x), 4) for x in v]
    i = int(np.argmax(r))
    r[i] = round(1.0 - (sum(r) - r[i]), 4)
    return tuple(r)


def _draw(kind: str, k: int, rng: np.random.Generator) -> tuple[float, ...]:
    if kind == "uniform":
        return _rounded(np.full(k, 1.0 / k))
    return _rounded(rng.dirichlet(np.ones(k)))


def _group_sizes(n: int, p: tuple[float, ...]) -> list[int]:
    """Robots per group, proportional to the pickup probabilities (largest remainder), at least one each."""
    k = len(p)
    sizes = [1] * k
    rest = n - k
    share = [pi * rest for pi in p]
    for i in range(k):
        sizes[i] += int(share[i])
    left = n - sum(sizes)
    order = sorted(range(k), key=lambda i: (-(share[i] - int(share[i])), i))
    for i in order[:left]:
        sizes[i] += 1
    return sizes


def _rects(g: Grid, cells: list[Cell]) -> list[tuple[int, int, int, int]]:
    """Cells as rectangles ``(x0, x1, y0, y1)``: row-major runs, stacked when consecutive rows share a span."""
    xy = sorted((g.xy(c)[1], g.xy(c)[0]) for c in cells)  # (y, x), row-major
    runs: list[list[int]] = []  # [x0, x1, y0, y1]
    for y, x in xy:
        if runs and runs[-1][2] == runs[-1][3] == y and runs[-1][1] == x - 1:
            runs[-1][1] = x
        else:
            runs.append([x, x, y, y])
    rects: list[list[int]] = []
    for x0, x1, y0, y1 in runs:
        if x1 > x0 and rects and rects[-1][0] == x0 and rects[-1][1] == x1 and rects[-1][3] == y0 - 1:
            rects[-1][3] = y1
        else:
            rects.append([x0, x1, y0, y1])
    return [(a, b, c, d) for a, b, c, d in rects]


def cell_list_toml(g: Grid, cells: list[Cell]) -> str:
    """A TOML cell list with runs and rectangles: ``[x, y]`` or ``{from = [x0, y0], to = [x1, y1]}``."""
    items = [f"[{x0}, {y0}]" if (x0, y0) == (x1, y1) else f"{{from = [{x0}, {y0}], to = [{x1}, {y1}]}}"
             for x0, x1, y0, y1 in _rects(g, cells)]
    return "[" + ", ".join(items) + "]"


def expand_order(g: Grid, cells: list[Cell]) -> list[Cell]:
    """The order in which the scenario reader expands :func:`cell_list_toml` of ``cells``."""
    return [g.cell(y, x) for x0, x1, y0, y1 in _rects(g, cells) for y in range(y0, y1 + 1) for x in range(x0, x1 + 1)]


def _fmt(v: float) -> str:
    return f"{v:.4f}".rstrip("0").rstrip(".") if v not in (0.0, 1.0) else f"{v:.1f}"


def generate_scenario(req: GenerateRequest, out: Path | None = None) -> str:
    """The TOML text of a generated scenario; raises ``InputError`` (one line) for impossible requests."""
    for name, val, lo in (("--robots", req.robots, 1), ("--pickups", req.pickups, 1), ("--drops", req.drops, 1),
                          ("--bay", req.bay, 1), ("--service-time", req.service_time_s, 1),
                          ("--load-time", req.load_time_s, 0), ("--seed", req.seed, 0),
                          ("--queue-cells", req.queue_cells, 0)):
        if val < lo:
            raise InputError(f"must be >= {lo}, got {val}", where=name)
    if req.loading_cells is not None and req.loading_cells < 1:
        raise InputError(f"must be >= 1, got {req.loading_cells}", where="--loading-cells")
    if not (math.isfinite(req.utilisation) and 0 < req.utilisation <= 1.5):
        raise InputError(f"must be in (0, 1.5], got {req.utilisation}", where="--utilisation")
    if req.hold not in ("at_pickup", "queue"):
        raise InputError(f"must be at_pickup or queue, got {req.hold!r}", where="--hold")
    if req.load_by not in ("drop", "fleet"):
        raise InputError(f"must be drop or fleet, got {req.load_by!r}", where="--load-by")
    if req.arrival not in ("poisson", "closed"):
        raise InputError(f"must be poisson or closed, got {req.arrival!r}", where="--arrival")
    if req.hold == "queue" and req.queue_cells < 1:
        raise InputError("hold = queue needs --queue-cells >= 1", where="--queue-cells")
    k, m, n = req.pickups, req.drops, req.robots
    if n < k:
        raise InputError(f"{n} robots cannot make {k} groups (one group per pickup point)", where="--robots")
    rng = np.random.default_rng(np.random.SeedSequence(req.seed))

    if req.demand in ("uniform", "dirichlet"):
        p = _draw(req.demand, k, rng)
    else:
        p = _parse_probs(req.demand, k, "--demand")
    if req.drop_table is not None:
        rows = req.drop_table.split(";")
        if len(rows) != k:
            raise InputError(f"{len(rows)} rows for {k} pickup points", where="--drop-table")
        table = tuple(_parse_probs(r, m, f"--drop-table row {i + 1}") for i, r in enumerate(rows))
    else:
        table = tuple(_draw("uniform" if req.demand == "uniform" else "dirichlet", m, rng) for _ in range(k))
    sizes = _group_sizes(n, p)

    grid = read_map(req.map_file)
    pl = _Placer(grid)
    if pl.floor == 0:
        raise InputError("map has no free cells", where=str(req.map_file))
    cand = [c for c in range(grid.size) if pl.through[c] and pl.near_wall(c) and pl.removable(c)]
    if len(cand) < k + m:
        raise InputError(f"only {len(cand)} free cells next to walls for {k + m} stations", where="--pickups/--drops")
    # farthest-point sampling of station sites over grid distances
    cand_arr = np.array(cand, dtype=np.int64)
    first = int(cand_arr[int(rng.integers(len(cand_arr)))])
    sites = [first]
    mind = grid.dist(first)[cand_arr].astype(np.int64)
    while len(sites) < k + m:
        mind[mind == UNREACHABLE] = -1
        i = int(np.argmax(mind))
        if mind[i] <= 0:
            raise InputError(f"room for only {len(sites)} stations, {k + m} asked", where="--pickups/--drops")
        sites.append(int(cand_arr[i]))
        mind = np.minimum(mind, grid.dist(sites[-1])[cand_arr].astype(np.int64))
    roles = ["P", "D"] * (k + m)
    pk_sites: list[Cell] = []
    dr_sites: list[Cell] = []
    for s, _role in zip(sites, roles, strict=False):
        if len(pk_sites) < k and (_role == "P" or len(dr_sites) >= m):
            pk_sites.append(s)
        else:
            dr_sites.append(s)

    avoid: set[Cell] = set(sites)
    drops = []
    for j, s in enumerate(dr_sites):
        if not pl.removable(s):
            raise InputError(f"no room for drop point D{j + 1} at {list(grid.xy(s))}", where="--drops")
        pl.take(s, keep_access=False)  # the fixed-base robot: an obstacle
        seeds = pl._through_nbrs(s)
        bay = pl.grow(seeds, req.bay, avoid)
        if len(bay) < req.bay:
            raise InputError(f"room for {len(bay)} bay cells at D{j + 1} {list(grid.xy(s))}, {req.bay} asked",
                             where="--bay")
        queue: list[Cell] = []
        if req.hold == "queue" and req.queue_cells:
            ring = {v for c in (s, *bay) for v in grid.neighbors[c]} | set(bay)  # keep the bay's doorway free
            queue = pl.grow(bay, req.queue_cells, avoid | ring, hug=True)
            if len(queue) < req.queue_cells:
                raise InputError(f"room for {len(queue)} queue cells at D{j + 1}, {req.queue_cells} asked",
                                 where="--queue-cells")
        drops.append((s, bay, queue))
    pickups = []
    for i, s in enumerate(pk_sites):
        want = sizes[i] if req.loading_cells is None else req.loading_cells
        if req.loading_cells is not None and req.loading_cells > sizes[i]:
            want = sizes[i]  # more loading cells than robots would never be used
        # fewer loading cells than robots: the robots share them and queue for one (docs/scenarios.md)
        shelf = [v for v in (s - 1, s + 1, s - grid.width, s + grid.width)
                 if 0 <= v < grid.size and abs(grid.xy(v)[0] - grid.xy(s)[0]) <= 1 and not grid.free[v]][:1]
        avoid.discard(s)
        cells = pl.grow([s], want, avoid)
        if len(cells) < want:
            raise InputError(f"room for {len(cells)} loading cells at P{i + 1} {list(grid.xy(s))}, {want} needed",
                             where="--loading-cells" if req.loading_cells is not None else "--robots")
        pickups.append((s, cells, shelf))
    station = {c for _s, cells, _sh in pickups for c in cells} | {c for s, b, q in drops for c in (s, *b, *q)}
    near_station = {v for c in station for v in grid.neighbors[c]} | station
    groups = []
    for i, (s, _cells, _sh) in enumerate(pickups):
        park = pl.grow([s], sizes[i], near_station, hug=True)
        if len(park) < sizes[i]:
            placed = sum(len(g) for g in groups) + len(park)
            raise InputError(f"the map has room for about {placed} parking cells that block no aisle, "
                             f"{n} robots asked", where="--robots")
        groups.append(park)
    if not pl.connected():  # guaranteed by the simple-point test; checked once globally all the same
        raise InputError("placing stations would cut the map's aisles", where=str(req.map_file))

    pd = [sum(p[i] * table[i][j] for i in range(k)) for j in range(m)]
    busiest = int(np.argmax(pd))
    cycle = 0.0
    if req.load_by == "fleet":
        cycle = _mean_cycle_s(grid, req, p, table, pickups, drops, groups)
        rate = req.utilisation * n / cycle
    else:
        rate = req.utilisation / (pd[busiest] * req.service_time_s)
    rate = float(f"{rate:.6g}")
    return _render(req, grid, out, p, table, sizes, pickups, drops, groups, pd, busiest, rate, cycle)


def _mean_cycle_s(grid: Grid, req: GenerateRequest, p, table, pickups, drops, groups) -> float:
    """A task's nominal cycle, averaged over the stream: from a group's first parking cell to its pickup site,
    load, to the drop point's first bay cell, transfer, and back to parking (one BFS per station)."""
    to_drop = [grid.dist(bay[0]) for _s, bay, _q in drops]
    total = 0.0
    for i, (s, _cells, _sh) in enumerate(pickups):
        home = groups[i][0]
        to_site = grid.dist(s)
        legs = sum(table[i][j] * (int(to_drop[j][s]) + int(to_drop[j][home])) for j in range(len(drops)))
        total += p[i] * (int(to_site[home]) + req.load_time_s + legs + req.service_time_s)
    return total


def _render(req: GenerateRequest, grid: Grid, out: Path | None, p, table, sizes, pickups, drops, groups, pd,
            busiest, rate, cycle) -> str:
    mp = Path(req.map_file)
    map_ref = str(mp.resolve())
    if out is not None:
        rel = os.path.relpath(mp.resolve(), Path(out).resolve().parent)
        if not rel.startswith(".."):
            map_ref = rel
    k, m = len(p), len(pd)
    stem = mp.stem
    name = f"{stem}-n{req.robots}-p{k}-d{m}-s{req.seed}"
    cmd = (f"mrsched scenario generate --map {mp.name} --robots {req.robots} --pickups {k} --drops {m} "
           f"--bay {req.bay} --demand {req.demand} --utilisation {req.utilisation} --seed {req.seed}")
    if req.loading_cells is not None:
        cmd += f" --loading-cells {req.loading_cells}"
    if req.hold != "at_pickup":
        cmd += f" --hold {req.hold} --queue-cells {req.queue_cells}"
    if req.load_by != "drop":
        cmd += f" --load-by {req.load_by}"
    if req.arrival != "poisson":
        cmd += f" --arrival {req.arrival}"
    rho = [rate * v * req.service_time_s for v in pd]
    if req.load_by == "fleet":
        load_note = [f"# load by fleet: rate = utilisation * robots / mean cycle = {req.utilisation:g} * {req.robots}"
                     f" / {cycle:.1f} s; busiest drop point D{busiest + 1} then has rho = {rho[busiest]:.3f}"]
    else:
        load_note = [f"# busiest drop point D{busiest + 1}: rho = rate * P(D{busiest + 1}) * service_time_s"
                     f" = {rate:.6g} * {pd[busiest]:.4f} * {req.service_time_s} = {rho[busiest]:.3f}"]
    if req.arrival == "closed":
        load_note.append("# arrival = closed: a task is released each time one is done (the rate is not used)")
    lines = [
        f"# Generated by: {cmd}",
        f"# {grid.width}x{grid.height} map; stations sit next to walls, spread by farthest-point sampling;",
        "# parking and stations leave the aisles connected. Cells are [x, y] or {from, to} rectangles.",
        f'name = "{name}"',
        f'description = "{req.robots} robots, {k} pickup points, {m} drop points on {stem}, seed {req.seed}"',
        "",
        "[map]",
        f'file = "{map_ref}"',
        "",
        "[task]",
        *load_note,
        "# P(D_j) = " + ", ".join(f"{v:.4f}" for v in pd),
        *(['arrival = "closed"'] if req.arrival == "closed" else []),
        f"arrival_rate_per_s = {rate!r}",
        f"service_time_s = {req.service_time_s}",
        f"load_time_s = {req.load_time_s}",
        "p = [" + ", ".join(_fmt(v) for v in p) + "]",
        "drop_table = [",
        *[f"  [{', '.join(_fmt(v) for v in row)}],  # P{i + 1}" for i, row in enumerate(table)],
        "]",
    ]
    if req.hold == "queue":
        lines += ["", "[stations]", 'hold = "queue"  # a robot whose bay is full waits in its drop point\'s queue']
    for i, (_s, cells, shelf) in enumerate(pickups):
        lines += ["", "[[pickups]]", f'name = "P{i + 1}"',
                  f"cells = {cell_list_toml(grid, cells)}  # {len(cells)} loading cells, group of {sizes[i]}"]
        if shelf:
            lines.append(f"shelf = {cell_list_toml(grid, shelf)}")
    for j, (s, bay, queue) in enumerate(drops):
        lines += ["", "[[drops]]", f'name = "D{j + 1}"', f"base = {cell_list_toml(grid, [s])}",
                  f"bay = {cell_list_toml(grid, bay)}"]
        if queue:
            lines.append(f"queue = {cell_list_toml(grid, queue)}")
    for i, park in enumerate(groups):
        lines += ["", "[[groups]]", f'name = "Ψ{i + 1}"',
                  f"parking = {cell_list_toml(grid, park)}  # {len(park)} robots"]
    return "\n".join(lines) + "\n"
