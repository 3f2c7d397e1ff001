"""Errors the CLI turns into one clear line and exit code 2."""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input (file, field, value); the CLI prints it as one line and exits with code 2.

    Library code names the input by its field (``field="planner.max_expansions"``, ``field="tasks"``); the CLI
    maps fields to its flags. ``where`` is a place already in the user's words (a file, a file's key, a flag).
    """

    def __init__(self, message: str, *, where: str | None = None, field: str | None = None) -> None:
        self.message = message
        self.where = where
        self.field = field
        place = where or field
        super().__init__(f"{place}: {message}" if place else message)
