"""The ``mrsched`` command line: one thin command per job; each lives in its own module.

Every command module exposes ``register(app)``. Bad input raises ``InputError``; ``main`` prints it as one
line on stderr and exits with code 2 (no traceback).
"""

from __future__ import annotations

import importlib
import sys

import typer

from mrsched import __version__
from mrsched.cli.voice import render
from mrsched.errors import InputError
from mrsched.sim.errors import SimulationError

COMMAND_MODULES = ("run", "scenario", "plan", "bench", "serve", "study", "plot", "lorr", "bag")

app = typer.Typer(
    name="mrsched",
    help="Human-on-the-loop, demand-aware multi-robot task scheduling.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"mrsched {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", is_eager=True, callback=_print_version,
                                 help="Print mrsched's version and exit."),
) -> None:
    """Human-on-the-loop, demand-aware multi-robot task scheduling."""


def _flags_without_metavar() -> None:
    """Show an on/off flag as ``--json``, not ``--json <bool>``: it takes no value (``--json true`` is an error).

    typer's rich help prints every option's type, flags included (its plain help already leaves them out), so
    the type column is left empty for flags and counters.
    """
    cls = typer.core.TyperOption
    shown = cls.display_type_rich
    if getattr(shown, "_flags_bare", False):
        return

    def display_type_rich(self, ctx):  # type: ignore[no-untyped-def]
        if (self.is_flag or self.count) and self.metavar is None:
            return None
        return shown(self, ctx)

    display_type_rich._flags_bare = True  # type: ignore[attr-defined]
    cls.display_type_rich = display_type_rich


def _register_all() -> None:
    _flags_without_metavar()
    for name in COMMAND_MODULES:
        importlib.import_module(f"mrsched.cli.{name}").register(app)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script and of ``python -m mrsched``."""
    _register_all()
    try:
        code = app(args=argv, standalone_mode=False)  # a command's ``typer.Exit(n)`` comes back as n
    except InputError as e:
        print(f"mrsched: error: {render(e)}", file=sys.stderr)  # a field named as the flag that sets it
        return 2
    except SimulationError as e:
        # Not bad input: the run itself stopped (an invariant broke, or the time limit passed with tasks left).
        print(f"mrsched: simulation stopped: {e}", file=sys.stderr)
        return 1
    except typer.Exit as e:
        return e.exit_code
    except typer.Abort as e:
        if isinstance(e.__cause__, KeyboardInterrupt):  # Ctrl-C outside a command's own handling (mrsched.interrupts)
            print("mrsched: interrupted by SIGINT: nothing written", file=sys.stderr)
            return 130
        print("mrsched: aborted", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("mrsched: interrupted by SIGINT: nothing written", file=sys.stderr)
        return 130
    except Exception as e:
        # Usage errors (a bad option value, an unknown option or command) from the click that typer uses —
        # typer may bundle its own copy, so recognise them by shape rather than by class.
        if hasattr(e, "format_message") and hasattr(e, "exit_code"):
            ctx = getattr(e, "ctx", None)
            where = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
            if e.format_message():  # empty: no arguments, the help was printed
                print(f"mrsched: error: {e.format_message()}{where}", file=sys.stderr)
            return 2
        raise
    return code if isinstance(code, int) else 0
