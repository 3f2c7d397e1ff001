"""``mrsched plan``: solve one MovingAI instance with prioritized planning, CBS, ECBS, PIBT or LaCAM."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from mrsched.errors import InputError

PLANNER_CHOICES = ("prioritized", "cbs", "ecbs", "pibt", "lacam")


def register(app: typer.Typer) -> None:
    @app.command("plan")
    def plan_cmd(
        map_file: Path = typer.Option(..., "--map", help="MovingAI .map file."),
        scen_file: Path = typer.Option(..., "--scen", help="MovingAI .scen file (the first N rows are used)."),
        agents: int | None = typer.Option(None, "--agents", help="Number of agents N (default: every row)."),
        planner: str = typer.Option("cbs", "--planner", help="prioritized, cbs, ecbs, pibt or lacam; cbs and ecbs "
                                    "take technique switches as name:key=value, e.g. cbs:wdg=1 or ecbs:ees=1:bypass=1 "
                                    "(docs/planning-eecbs.md)."),
        w: float | None = typer.Option(None, "--w", help="ECBS suboptimality bound (>= 1; default 1.5; ecbs only)."),
        time_limit: float = typer.Option(60.0, "--time-limit", help="Deadline in seconds."),
        max_nodes: int = typer.Option(1_000_000, "--max-nodes", help="High-level node budget."),
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
        out: Path | None = typer.Option(None, "--out", help="Write the paths as 't:(x,y),...' lines."),
    ) -> None:
        """Solve a MAPF instance; statistics use stable names (see docs/planning.md)."""
        from mrsched.planning import parse_planner_spec
        from mrsched.planning.options import PLAN_DEFAULTS, check_value, technique_options
        from mrsched.planning.solve import solve
        from mrsched.world.movingai import format_paths, read_map, read_scen

        planner, spec = parse_planner_spec(planner)
        techniques = ({**PLAN_DEFAULTS.get(planner, {}), **technique_options(planner, spec)}
                      if planner in PLANNER_CHOICES else {})
        if planner not in PLANNER_CHOICES:
            valid = ", ".join(PLANNER_CHOICES)
            hint = " ('astar' is now 'prioritized': prioritized planning)" if planner == "astar" else ""
            raise InputError(f"unknown planner {planner!r}{hint}; valid: {valid}", where="--planner")
        if agents is not None and agents < 1:
            raise InputError(f"must be at least 1, got {agents}", where="--agents")
        if w is not None and planner != "ecbs":
            raise InputError(f"applies to ecbs only, not {planner}", where="--w")
        check_value("w", w if w is not None else 1.5)
        check_value("time_limit_s", time_limit)
        check_value("max_nodes", max_nodes)
        w_used = (1.5 if w is None else w) if planner == "ecbs" else None
        grid = read_map(map_file)
        entries = read_scen(scen_file, grid, agents)
        starts = [e.start for e in entries]
        goals = [e.goal for e in entries]
        res = solve(grid, starts, goals, planner, w=w_used, time_limit_s=time_limit, max_nodes=max_nodes,
                    options=techniques)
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
        if as_json:
            typer.echo(json.dumps(doc))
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
