"""``mrsched bag recover FILE``: a complete, indexed MCAP file from a bag whose recording was killed."""

from __future__ import annotations

from pathlib import Path

import typer

from mrsched.outputs import check_out_file


def register(app: typer.Typer) -> None:
    bag_app = typer.Typer(help="Work with recorded MCAP bags.", no_args_is_help=True)
    app.add_typer(bag_app, name="bag")

    @bag_app.command("recover")
    def recover(
        file: Path = typer.Argument(..., help="The bag to recover: an unfinished X.mcap.<random>.part, or any "
                                    "MCAP file whose end is missing or torn."),
        out: Path | None = typer.Option(None, "--out", help="Where to write the recovered bag (default: the "
                                        "X.mcap the .part was recorded as, else <name>.recovered.mcap)."),
    ) -> None:
        """Keep every intact record of FILE (up to a torn tail) and write them as a complete, indexed MCAP file
        (summary, chunk index, statistics)."""
        from mrsched.live.rosview.recover import default_out, recover_bag

        target = out if out is not None else default_out(file)
        check_out_file(target, "--out")
        got = recover_bag(file, target)
        torn = f", ignored a torn tail of {got.torn_bytes} bytes" if got.torn_bytes else ""
        typer.echo(f"recovered {got.messages} messages on {got.channels} channels from {file} into {got.out}{torn}")
