"""`mrsched run` (in progress)."""

import typer


def register(app: typer.Typer) -> None:
    """Not yet registered."""
