"""The import graph keeps the packages apart (docs/architecture.md): ONE table says what every package and
top-level module may import, counting imports inside functions; the graph of what is imported has no cycle.

A new package or top-level module fails :func:`test_every_package_and_module_has_a_row` until it gets a row.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "mrsched"

_BASE = {"errors", "types"}
#: What each unit (a package below mrsched/, live/'s ROS-view package, or a top-level module) may import of
#: mrsched. "__init__" is the package itself (``from mrsched import __version__``).
ALLOWED: dict[str, set[str]] = {
    "__init__": set(),
    "__main__": {"cli"},
    "errors": set(),
    "types": set(),
    "machine": {"planning"},  # the record beside a benchmark names the planning engine that ran
    "fields": {"errors"},
    "registry": {"errors"},  # the component registry; it loads the built-in components by module name only
    "interrupts": set(),  # SIGINT/SIGTERM handling of the long commands
    "outputs": {"errors"},  # output paths checked before any work
    "records": _BASE | {"world"},  # strict readers of run.json and commands.json
    "world": _BASE | {"fields"},
    "tasks": _BASE | {"world", "registry"},
    "planning": _BASE | {"world", "registry"},
    "bandits": _BASE,
    "scheduling": _BASE | {"bandits", "registry"},
    "checks": _BASE | {"planning", "scheduling", "world"},
    "sim": _BASE | {"__init__", "planning", "scheduling", "tasks", "world"},
    "bench": _BASE | {"interrupts", "machine", "planning", "records", "registry", "scheduling", "sim", "tasks",
                      "world"},
    "rosbridge": _BASE,  # the protocol: it could be lifted out whole
    "study": _BASE | {"bandits", "rosbridge", "world"},  # never the simulator or the console
    "live.rosview": _BASE | {"rosbridge", "sim", "world"},  # the ROS view: message mapping and bag writer
    "lorr": _BASE | {"planning", "tasks"},  # the LoRR problems, its own step loop; the native engine (planning)
    "live": _BASE | {"live.rosview", "planning", "rosbridge", "scheduling", "sim", "tasks", "world"},
    "cli": _BASE | {"__init__", "bench", "checks", "fields", "interrupts", "live", "live.rosview", "lorr", "machine",
                    "outputs", "planning", "records", "registry", "rosbridge", "scheduling", "sim", "study", "tasks",
                    "world"},
}


def unit_of_file(path: Path) -> str:
    rel = path.relative_to(SRC)
    if len(rel.parts) == 1:
        return rel.stem
    if rel.parts[:2] == ("live", "rosview"):
        return "live.rosview"
    return rel.parts[0]


def unit_of_module(module: str) -> str:
    parts = module.split(".")[1:]
    if not parts:
        return "__init__"
    if parts[:2] == ["live", "rosview"]:
        return "live.rosview"
    return parts[0]


def imports(path: Path) -> Iterator[tuple[int, str]]:
    """(line, imported mrsched module) of every import in ``path``, at any depth (function-level ones too)."""
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            yield from ((node.lineno, a.name) for a in node.names if a.name.startswith("mrsched"))
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module == "mrsched":  # from mrsched import x: x may be a module or a name of the package
                yield from ((node.lineno, f"mrsched.{a.name}" if (SRC / a.name).exists()
                             or (SRC / f"{a.name}.py").exists() else "mrsched") for a in node.names)
            elif node.module.startswith("mrsched."):
                yield node.lineno, node.module


def sources() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py"))


def graph() -> dict[str, dict[str, list[str]]]:
    """unit → imported unit → the places (file:line) that import it."""
    out: dict[str, dict[str, list[str]]] = {}
    for path in sources():
        u = unit_of_file(path)
        edges = out.setdefault(u, {})
        for line, module in imports(path):
            v = unit_of_module(module)
            if v != u:
                edges.setdefault(v, []).append(f"{path.relative_to(SRC)}:{line}")
    return out


def test_the_checker_sees_imports_at_every_depth() -> None:
    """The table is only worth something if the checker finds the imports that are there, lazy ones too."""
    g = graph()
    assert "rosbridge" in g["live"] and "sim" in g["live"] and "live.rosview" in g["live"]
    assert any("cli/run.py" in where for where in g["cli"]["sim"])  # cli imports sim inside its commands
    assert "__init__" in g["sim"]  # from mrsched import __version__


def test_every_package_and_module_has_a_row() -> None:
    missing = sorted(set(graph()) - set(ALLOWED))
    assert not missing, f"add a row to ALLOWED in tests/test_architecture.py for: {missing}"


def test_every_import_is_allowed_by_the_table() -> None:
    bad = [f"{u} imports {v} ({', '.join(where[:3])})" for u, edges in graph().items() for v, where in edges.items()
           if v not in ALLOWED.get(u, set())]
    assert not bad, "imports the table does not allow:\n" + "\n".join(bad)


def _cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the directed graph ``edges`` (as a list of nodes), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(u: str) -> list[str] | None:
        state[u] = 1
        stack.append(u)
        for v in sorted(edges.get(u, ())):
            if state.get(v) == 1:
                return [*stack[stack.index(v):], v]
            if v not in state and (found := visit(v)):
                return found
        stack.pop()
        state[u] = 2
        return None

    for u in sorted(edges):
        if u not in state and (found := visit(u)):
            return found
    return None


def test_no_cycle_between_packages() -> None:
    actual = {u: set(edges) for u, edges in graph().items()}
    assert _cycle(actual) is None, f"import cycle between packages: {' -> '.join(_cycle(actual) or [])}"
    assert _cycle(ALLOWED) is None, f"the table itself allows a cycle: {' -> '.join(_cycle(ALLOWED) or [])}"


def test_the_cycle_finder_finds_cycles() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_live_reads_the_engine_only_through_simulation() -> None:
    bad = []
    for path in sorted((SRC / "live").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "mrsched.sim.engine" and \
                    {a.name for a in node.names} - {"Simulation"}:
                bad.append(path.name)
    assert not bad, f"live/ may take only Simulation from sim.engine: {bad}"


#: The simulation is stepped in exactly one loop: Simulation.advance (observers watch, RealtimeRunner paces).
#: lorr/ is left out: it steps its own LoRR run (lorr/run.py), not a Simulation.
def test_one_loop_steps_a_simulation() -> None:
    calls = [f"{p.relative_to(SRC)}:{n.lineno}" for p in sources() if not p.is_relative_to(SRC / "lorr")
             for n in ast.walk(ast.parse(p.read_text()))
             if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) and n.func.attr == "step"
             and not n.args]
    assert len(calls) == 1 and calls[0].startswith("sim/engine.py:"), calls


# Packages where no code reads or writes another object's private member (``obj._name`` with obj not self/cls).
NO_PRIVATE_ACCESS = ("sim", "live", "tasks", "scheduling", "bandits", "bench", "study", "rosbridge", "checks",
                     "lorr")


@pytest.mark.parametrize("package", NO_PRIVATE_ACCESS)
def test_no_private_member_of_another_object_is_touched(package: str) -> None:
    bad = []
    for path in sorted((SRC / package).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and re.match(r"_[^_]", node.attr) and not (
                    isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                bad.append(f"{path.relative_to(SRC)}:{node.lineno} {ast.unparse(node)}")
    assert not bad, bad


def test_no_mixins_speak_for_their_host() -> None:
    text = {p: p.read_text() for p in sources()}
    for needle in ("self: Simulation", "self: Hub"):
        assert not [p.name for p, t in text.items() if needle in t], needle
    slf = sorted(str(p.relative_to(SRC)) for p, t in text.items() if "noqa: SLF001" in t)
    assert not slf, f"private members read from outside their class: {slf}"


def test_hol_is_gone() -> None:
    assert not (SRC / "hol").exists()
