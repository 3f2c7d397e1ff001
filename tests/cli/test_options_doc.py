"""docs/options.md is generated from the components' option declarations and must match them."""

from __future__ import annotations

from pathlib import Path

from mrsched import registry

DOC = Path(__file__).resolve().parents[2] / "docs" / "options.md"


def test_the_options_page_matches_the_declarations():
    assert DOC.read_text() == registry.options_page(), (
        "docs/options.md is out of date; regenerate it: python -c \"from mrsched.registry import options_page; "
        "print(options_page(), end='')\" > docs/options.md")


def test_every_registered_component_has_a_row():
    text = DOC.read_text()
    for kind in registry.KINDS:
        for name in registry.names(kind):
            assert f"| `{name}` |" in text, (kind, name)


def test_a_declared_range_is_shown():
    assert "| `ecbs` | `w` | float | 1.5 | >= 1 |" in DOC.read_text()
    assert "| `darts` | `epsilon` | float | 0.1 | in [0, 1] |" in DOC.read_text()
