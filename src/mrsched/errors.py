"""Errors the CLI turns into one clear line and exit code 2."""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input (file, field, value); the CLI prints it as one line and exits with code 2."""

    def __init__(self, message: str, *, where: str | None = None) -> None:
        self.where = where
        super().__init__(f"{where}: {message}" if where else message)
