"""``mrsched plot trajectories DIR``: a run's robot trajectories on the map (the paper's Figure 6), PNG or GIF."""

from __future__ import annotations

from pathlib import Path

import typer

from mrsched.errors import InputError


def register(app: typer.Typer) -> None:
    plot = typer.Typer(help="Figures of a finished run.", no_args_is_help=True)
    app.add_typer(plot, name="plot")

    @plot.command("trajectories")
    def trajectories_cmd(
        run_dir: Path = typer.Argument(..., help="A run directory written by `mrsched run --trace`."),
        robots: str = typer.Option(None, help="Robots to draw, e.g. 1,3,15-20 or M1,M3 (default: all)."),
        t_from: float = typer.Option(None, "--from", help="First second drawn (default: the trace's first)."),
        t_to: float = typer.Option(None, "--to", help="Last second drawn (default: the trace's last)."),
        gif: bool = typer.Option(False, "--gif", help="Also write an animated trajectories.gif."),
        out: Path = typer.Option(None, help="Where to write trajectories.png (default: RUN_DIR/trajectories.png)."),
    ) -> None:
        """Draw each robot's path over a time window on the warehouse map."""
        if not run_dir.is_dir():  # answered before the plotting libraries load (seconds on a busy machine)
            what = "no such directory" if not run_dir.exists() else "not a directory"
            raise InputError(f"{what}; give a run directory written by `mrsched run --trace --out DIR`",
                             where=str(run_dir))
        if not (run_dir / "trace.parquet").is_file():
            raise InputError("no trace.parquet here; write one with `mrsched run --trace --out DIR`",
                             where=str(run_dir))
        from mrsched.bench.trajectories import animate_trajectories, parse_robots, plot_trajectories, window
        from mrsched.sim.record import read_run_record
        from mrsched.sim.trace import read_trace
        from mrsched.world.builtin import load_scenario

        rec = read_run_record(run_dir)
        sc = load_scenario(rec["scenario"], rec.get("overrides") or {})
        trace = read_trace(run_dir)
        ids = parse_robots(robots, len(sc.robot_groups()))
        lo, hi = window(trace, t_from, t_to)
        png = out if out is not None else run_dir / "trajectories.png"
        if png.suffix.lower() != ".png":
            raise InputError(f"must end in .png, got {png.name!r}", where="--out")
        from mrsched.outputs import check_out_file

        check_out_file(png, "--out")  # before the drawing, not after it
        written = [plot_trajectories(trace, sc, png, ids, lo, hi)]
        if gif:
            written.append(animate_trajectories(trace, sc, png.with_suffix(".gif"), ids, lo, hi))
        typer.echo("wrote " + ", ".join(str(p) for p in written))
