"""The machine record beside every benchmark says which planning engine ran, so a stale build cannot pass unnoticed."""

from __future__ import annotations

import pytest

from mrsched import machine
from mrsched.planning import engine


def test_machine_line_names_the_engine() -> None:
    info = machine.machine_info()
    want = "native" if engine.available() else "pure Python"
    assert info["planning engine"].startswith(want)
    assert machine.machine_line().endswith(f"planning engine {info['planning engine']}")


@pytest.mark.parametrize(("why", "said"), [("built from other sources (a stale build; rebuild)", "stale"),
                                           ("not built (No module named _native)", "missing")])
def test_a_native_engine_that_cannot_load_is_named(monkeypatch: pytest.MonkeyPatch, why: str, said: str) -> None:
    monkeypatch.delenv(engine.ENV, raising=False)
    monkeypatch.setattr(engine, "_loaded", (None, why))
    assert machine.machine_info()["planning engine"] == f"pure Python: the native build is {said}"


def test_the_forced_pure_python_engine_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(engine.ENV, "1")
    assert machine.machine_info()["planning engine"] == f"pure Python ({engine.ENV}=1)"
