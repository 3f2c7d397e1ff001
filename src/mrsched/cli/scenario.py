"""``mrsched scenario show|check|export|generate``: inspect, validate and generate warehouse scenarios."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from mrsched.cli import voice
from mrsched.errors import InputError


def _ascii_map(sc) -> str:
    """The map with stations marked: 1..5 loading cells, a/b/c bays, D fixed-base robots, p parking."""
    g = sc.grid
    rows = [["." if g.free[r * g.width + c] else "@" for c in range(g.width)] for r in range(g.height)]

    def mark(cells, ch):
        for cell in cells:
            r, c = g.rc(cell)
            rows[r][c] = ch

    for i, pk in enumerate(sc.pickups):
        mark(pk.cells, str(i + 1) if i < 9 else "P")
    for j, d in enumerate(sc.drops):
        mark(d.bay, "abcdefghij"[j] if j < 10 else "b")
        mark(d.base, "D")
    for grp in sc.groups:
        mark(grp.parking, "p")
    return "\n".join("".join(r) for r in rows)


_SET_HELP = "Override a field by its TOML path, e.g. task.arrival_rate_per_s=0.02 (repeatable)."


def register(app: typer.Typer) -> None:
    sub = typer.Typer(help="Inspect and validate scenarios.", no_args_is_help=True)
    app.add_typer(sub, name="scenario")

    @sub.command("show")
    def show(name: str = typer.Argument("paper", help="Built-in name or .toml file."),
             sets: list[str] | None = typer.Option(None, "--set", metavar="KEY=VALUE", help=_SET_HELP)) -> None:
        """Print a scenario: map, stations, groups, probabilities, arrival rate."""
        from mrsched.world.builtin import load_scenario
        from mrsched.world.overrides import parse_sets

        voice.check_not_directory(name, "scenario")
        sc = load_scenario(name, parse_sets(sets))
        con = Console()
        con.print(f"[bold]{sc.name}[/bold] — {sc.description}")
        arrivals = ("closed: a task released each time one is done" if sc.arrival == "closed" else
                    f"arrival rate {sc.arrival_rate_per_s} tasks/s ({sc.arrival_rate_per_s * 3600:.1f}/h)")
        con.print(f"map {sc.grid.width}×{sc.grid.height}, {int(sc.grid.free.sum())} free cells; "
                  f"{sc.n_robots} robots; {arrivals}; transfer {sc.service_time_s} s; load {sc.load_time_s} s")
        t = Table(title="pickup points, groups and the drop table (Table I)")
        for col in ["pickup", "p", "group", "robots", *[d.name for d in sc.drops]]:
            t.add_column(col, justify="right")
        k = 0
        for i, (pk, grp) in enumerate(zip(sc.pickups, sc.groups, strict=True)):
            robots = f"M{k + 1}–M{k + grp.size}"
            k += grp.size
            t.add_row(pk.name, f"{sc.p[i]:.3f}", grp.name, robots, *[f"{q:.3f}" for q in sc.drop_table[i]])
        con.print(t)
        if sc.shift is not None:
            con.print(f"demand shift after task {sc.shift.after_tasks}: p = {list(sc.shift.p)}")
        con.print("legend: 1-5 loading cells of P1-P5, a/b/c waiting bays, D fixed-base robots, p parking, @ wall")
        typer.echo(_ascii_map(sc))

    @sub.command("check")
    def check(file: Path = typer.Argument(..., help="Scenario .toml file.")) -> None:
        """Validate a scenario file; prints 'ok' or one line naming the problem (exit 2)."""
        from mrsched.world.scenario import load_scenario_file

        voice.check_not_directory(file, "scenario")
        sc = load_scenario_file(file)
        typer.echo(f"ok: {file}: {sc.name}, {sc.grid.width}x{sc.grid.height} map, {sc.n_robots} robots, "
                   f"{len(sc.pickups)} pickup points, {len(sc.drops)} drop points")

    @sub.command("export")
    def export(name: str = typer.Argument("paper"), out: Path = typer.Option(..., help="Output .toml file."),
               sets: list[str] | None = typer.Option(None, "--set", metavar="KEY=VALUE", help=_SET_HELP)) -> None:
        """Write a scenario as a TOML file, a starting point for your own warehouse."""
        from mrsched.world.builtin import load_scenario
        from mrsched.world.overrides import parse_sets
        from mrsched.world.scenario_toml import scenario_to_toml_text

        voice.check_not_directory(name, "scenario")
        sc = load_scenario(name, parse_sets(sets))
        try:
            out.write_text(scenario_to_toml_text(sc))
        except OSError as e:
            raise InputError(f"cannot write: {e.strerror}", where=f"--out {out}") from None
        typer.echo(f"wrote {out}")

    @sub.command("generate")
    def generate(
        map_file: Path = typer.Option(..., "--map", help="MovingAI .map file."),
        robots: int = typer.Option(..., "--robots", help="Number of mobile robots N (>= 1)."),
        pickups: int = typer.Option(..., "--pickups", help="Number of pickup points K (one group each; >= 1)."),
        drops: int = typer.Option(..., "--drops", help="Number of drop points M (>= 1)."),
        bay: int = typer.Option(3, "--bay", help="Waiting-bay cells per drop point (>= 1)."),
        loading_cells: int | None = typer.Option(None, "--loading-cells",
                                                 help="Loading cells per pickup point (default: one per robot)."),
        demand: str = typer.Option("dirichlet", "--demand", help="uniform, dirichlet or 'p1,p2,...'."),
        drop_table: str | None = typer.Option(None, "--drop-table", help="Rows 'q11,q12;q21,q22' (default: drawn)."),
        utilisation: float = typer.Option(0.8, "--utilisation",
                                          help="Load of the busiest drop point (or of the fleet), in (0, 1.5]."),
        load_by: str = typer.Option("drop", "--load-by",
                                    help="What --utilisation loads: drop (the busiest drop point) or fleet (the "
                                         "mobile robots, from the mean nominal cycle)."),
        arrival: str = typer.Option("poisson", "--arrival",
                                    help="poisson (at the rate) or closed (a new task each time one is done)."),
        service_time: int = typer.Option(55, "--service-time", help="Transfer time at a drop point (s, >= 1)."),
        load_time: int = typer.Option(5, "--load-time", help="Loading time at a pickup point (s, >= 0)."),
        hold: str = typer.Option("at_pickup", "--hold",
                                 help="Where a robot waits for a full bay: at_pickup or queue (queue cells)."),
        queue_cells: int = typer.Option(0, "--queue-cells",
                                        help="Queue cells per drop point (with --hold queue; >= 0)."),
        seed: int = typer.Option(0, "--seed", help="Seed: the same seed writes the same file."),
        out: Path = typer.Option(..., "--out", help="Output .toml file."),
    ) -> None:
        """Generate a scenario for any MovingAI map; the file passes 'scenario check'."""
        from mrsched.world.generate import GenerateRequest, generate_scenario
        from mrsched.world.scenario import scenario_from_dict

        req = GenerateRequest(map_file=map_file, robots=robots, pickups=pickups, drops=drops, bay=bay,
                              loading_cells=loading_cells, demand=demand, drop_table=drop_table,
                              utilisation=utilisation, service_time_s=service_time, load_time_s=load_time,
                              seed=seed, hold=hold, queue_cells=queue_cells, load_by=load_by, arrival=arrival)
        text = generate_scenario(req, out)
        import tomllib

        scenario_from_dict(tomllib.loads(text), source=str(out), base_dir=out.resolve().parent)  # nothing half-written
        try:
            out.write_text(text)
        except OSError as e:
            raise InputError(f"cannot write: {e.strerror}", where=f"--out {out}") from None
        typer.echo(f"wrote {out}: {robots} robots, {pickups} pickup points, {drops} drop points")
