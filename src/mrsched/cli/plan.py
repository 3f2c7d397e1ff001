"""``mrsched plan``: solve one MovingAI instance with a registered one-shot solver (prioritized planning, CBS, ECBS,
plain CBS, PIBT or LaCAM)."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from mrsched.cli import voice
from mrsched.errors import InputError

#: The solver options ``mrsched plan`` sets through flags of its own.
SOLVER_FLAGS = {"solver.w": "--w", "solver.time_limit_s": "--time-limit", "solver.max_nodes": "--max-nodes"}


def _solver_names() -> str:
    from mrsched import registry

    names = registry.names("solver")
    return ", ".join(names[:-1]) + " or " + names[-1]


#: ``mrsched plan``'s exit codes (docs/planning.md): 0 a plan, 2 bad input, 3 proved that no plan exists,
#: 4 no plan within the limits (time, node or expansion budget, memory) or an incomplete planner gave up.
EXIT_SOLVED, EXIT_INFEASIBLE, EXIT_NO_PLAN = 0, 3, 4


def plan_exit_code(status: str) -> int:
    """The exit code for a planner status (the statistics are printed either way)."""
    if status == "solved":
        return EXIT_SOLVED
    return EXIT_INFEASIBLE if status == "infeasible" else EXIT_NO_PLAN


def register(app: typer.Typer) -> None:
    @app.command("plan")
    def plan_cmd(
        map_file: Path = typer.Option(..., "--map", help="MovingAI .map file."),
        scen_file: Path = typer.Option(..., "--scen", help="MovingAI .scen file (the first N rows are used)."),
        agents: int | None = typer.Option(None, "--agents", help="Number of agents N (default: every row)."),
        planner: str = typer.Option("cbs", "--planner", help=f"{_solver_names()}; options as name:key=value, e.g. "
                                    "cbs:wdg=1 or ecbs:ees=1:bypass=1 (docs/planning.md lists them)."),
        w: float | None = typer.Option(None, "--w", help="ECBS suboptimality bound (>= 1; default 1.5; ecbs only)."),
        time_limit: float = typer.Option(60.0, "--time-limit", help="Deadline in seconds (> 0)."),
        max_nodes: int | None = typer.Option(
            None, "--max-nodes", help="High-level node budget (>= 1; default 1000000; solvers that have one)."),
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
        out: Path | None = typer.Option(None, "--out", help="Write the paths as 't:(x,y),...' lines."),
    ) -> None:
        """Solve a MAPF instance; statistics use stable names (see docs/planning.md).

        Exit code 0: solved; 2: bad input; 3: proved infeasible; 4: no plan within the limits.
        """
        from mrsched import registry
        from mrsched.planning.options import PLAN_DEFAULTS, TECHNIQUES, technique_options
        from mrsched.world.movingai import format_paths, read_map, read_scen

        with voice.flags(SOLVER_FLAGS):
            name, spec = registry.parse_spec(planner, "solver")
            planner = registry.entry("solver", name).name
            tech = {k: v for k, v in spec.items() if k in TECHNIQUES.get(planner, ())}
            techniques = {**PLAN_DEFAULTS.get(planner, {}), **technique_options(planner, tech)}
            declared = {f.name for f, _ in registry.fields(registry.entry("solver", planner).options)}
            if max_nodes is not None and "max_nodes" not in declared:
                have = [n for n in registry.names("solver")
                        if any(f.name == "max_nodes" for f, _ in registry.fields(registry.entry("solver", n).options))]
                raise InputError(f"{planner} has no node budget (solvers with one: {', '.join(have)})",
                                 where="--max-nodes")
            given = {"w": w, "time_limit_s": time_limit, "max_nodes": max_nodes}
            opts = registry.options("solver", planner, {**spec, **{k: v for k, v in techniques.items()
                                                                   if k not in spec}}, given)
        if agents is not None and agents < 1:
            raise InputError(f"must be at least 1, got {agents}", where="--agents")
        w_used = getattr(opts, "w", None)
        if out is not None:
            from mrsched.outputs import check_out_file

            check_out_file(out, "--out")  # before the search, not after it
        grid = read_map(map_file)
        entries = read_scen(scen_file, grid, agents)
        starts = [e.start for e in entries]
        goals = [e.goal for e in entries]
        res = registry.entry("solver", planner).factory(opts)(grid, starts, goals)
        paths_xy = None if res.paths is None else [[list(grid.xy(c)) for c in p] for p in res.paths]
        doc = {
            "status": res.status.value,
            "planner": planner,
            "w": w_used,
            "techniques": techniques,
            "map": str(map_file),
            "scen": str(scen_file),
            "agents": len(entries),
            "sum_of_costs": res.sum_of_costs if res.paths is not None else None,
            "makespan": res.makespan if res.paths is not None else None,
            "lower_bound": res.lower_bound,
            "runtime_s": round(res.runtime_s, 6),
            "high_level_expanded": res.high_level_expanded,
            "high_level_generated": res.high_level_generated,
            "low_level_expanded": res.low_level_expanded,
            "valid": res.stats.get("valid") if res.paths is not None else None,
            "reason": res.reason,
            "paths": paths_xy,
        }
        if res.stats.get("errors"):
            doc["errors"] = res.stats["errors"]
        if out is not None:
            if res.paths is None:
                raise InputError(f"no paths to write: status {res.status.value}", where="--out")
            try:
                out.write_text(format_paths(grid, res.paths))
            except OSError as e:
                raise InputError(f"cannot write: {e.strerror}", where=str(out)) from None
        code = plan_exit_code(res.status.value)
        if as_json:
            typer.echo(json.dumps(doc))
            if code:
                raise typer.Exit(code)
            return
        label = f"ecbs({w_used})" if planner == "ecbs" else planner
        table = Table(title=f"{label} · {map_file.name} · {len(entries)} agents")
        table.add_column("statistic")
        table.add_column("value", justify="right")
        for key in ("status", "sum_of_costs", "makespan", "lower_bound", "runtime_s", "high_level_expanded",
                    "high_level_generated", "low_level_expanded", "valid", "reason"):
            if doc[key] is not None and doc[key] != "":
                table.add_row(key, str(doc[key]))
        Console().print(table)
        if out is not None:
            Console().print(f"wrote {out}")
        if code:
            raise typer.Exit(code)
