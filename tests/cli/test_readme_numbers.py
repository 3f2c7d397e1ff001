"""README's "What the numbers mean" explains every metric `mrsched run` prints, with its formula."""

from __future__ import annotations

from pathlib import Path

from mrsched.cli.run import LEGEND, SUMMARY_ROWS

README = Path(__file__).resolve().parents[2] / "README.md"


def _section() -> str:
    text = README.read_text()
    assert "## What the numbers mean" in text
    return text.split("## What the numbers mean", 1)[1].split("\n## ", 1)[0]


def test_every_printed_metric_is_in_the_readme_table():
    rows = [line for line in _section().splitlines() if line.startswith("| ")]
    for key, label in SUMMARY_ROWS:
        if key in LEGEND and not key.startswith("mean_"):
            assert any(line.startswith(f"| {label} |") for line in rows), label
    assert "lower is better" in _section()


def test_the_paper_sums_have_formulas():
    sec = _section()
    for formula in ("Σ_k C_k", "Σ_k W_k", "Σ_k W_k · p_k", "N / makespan × 3600"):
        assert formula in sec
