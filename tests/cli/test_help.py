"""Every ``--help`` shows on/off flags bare (``--json``, not ``--json <bool>``), and every command has help."""

from __future__ import annotations

import pytest
import typer

from mrsched.cli import _register_all, app, main


def _commands() -> list[list[str]]:
    _register_all()
    root = typer.main.get_command(app)
    found: list[list[str]] = [[]]

    def walk(cmd, path: list[str]) -> None:  # typer bundles its own click: recognise groups by shape
        if hasattr(cmd, "commands"):
            for name, sub in cmd.commands.items():
                found.append([*path, name])
                walk(sub, [*path, name])

    walk(root, [])
    return found


COMMANDS = _commands()


def test_the_walk_finds_the_commands():
    assert {"run", "bench", "serve", "plan"} <= {c[0] for c in COMMANDS if c}
    assert ["scenario", "check"] in COMMANDS and len(COMMANDS) > 10


@pytest.mark.parametrize("path", COMMANDS, ids=lambda p: " ".join(p) or "mrsched")
def test_help_has_no_bool_metavar(path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "160")
    assert main([*path, "--help"]) == 0
    out = capsys.readouterr().out
    assert "--help" in out and "Show this message" in out
    assert "<bool>" not in out, out
