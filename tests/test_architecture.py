"""The import graph keeps the packages apart (docs/architecture.md): a protocol that needs nothing of mrsched,
apps that read the simulator through its public boundary."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "mrsched"


def imports_of(package: str) -> list[tuple[str, str, tuple[str, ...]]]:
    """(module file, imported module, imported names) for every ``import``/``from`` in ``package``, lazy ones too."""
    found = []
    for path in sorted((SRC / package).rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found += [(path.name, a.name, ()) for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found.append((path.name, node.module, tuple(a.name for a in node.names)))
    return found


def test_the_checker_sees_imports() -> None:
    """The graph test below is only worth something if it finds the imports that are there."""
    live = imports_of("live")
    assert any(mod.startswith("mrsched.rosbridge") for _, mod, _ in live)
    assert any(mod.startswith("mrsched.sim") for _, mod, _ in live)


def test_rosbridge_imports_nothing_of_mrsched_but_errors_and_types() -> None:
    bad = [(f, m) for f, m, _ in imports_of("rosbridge")
           if m.startswith("mrsched") and not m.startswith(("mrsched.rosbridge", "mrsched.errors", "mrsched.types"))]
    assert not bad, f"rosbridge/ must not import these: {bad}"


@pytest.mark.parametrize("package", ["sim", "world", "planning", "scheduling", "bandits", "tasks", "bench"])
def test_core_packages_do_not_import_the_apps(package: str) -> None:
    bad = [(f, m) for f, m, _ in imports_of(package)
           if m.startswith(("mrsched.rosbridge", "mrsched.study", "mrsched.live", "mrsched.cli"))]
    assert not bad, f"{package}/ must not import the apps or the CLI: {bad}"


def test_live_reads_the_engine_only_through_simulation_and_its_view() -> None:
    bad = []
    for f, m, names in imports_of("live"):
        if m == "mrsched.sim.engine" and set(names) - {"Simulation"}:
            bad.append((f, names))
        if m.startswith("mrsched.study"):
            bad.append((f, m))
    assert not bad, f"live/ may take only Simulation from sim.engine, and nothing from study/: {bad}"


def test_study_does_not_import_the_simulator_or_live() -> None:
    bad = [(f, m) for f, m, _ in imports_of("study") if m.startswith(("mrsched.sim", "mrsched.live"))]
    assert not bad, f"study/ must not import sim/ or live/: {bad}"


def test_hol_is_gone() -> None:
    assert not (SRC / "hol").exists()
