"""The browser tests' accessibility check: axe-core (npm, installed by scripts/setup-tests.sh into tests/node)
injected into a Playwright page; the serious and critical violations it finds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from servertools import NODE_DIR, require_tool

AXE = NODE_DIR / "node_modules" / "axe-core" / "axe.min.js"
SEVERE = ("serious", "critical")


def axe_violations(page: Any, context: str = "document") -> list[dict[str, Any]]:
    """Run axe-core's WCAG 2.x A/AA rules (and its best practices) over ``context``; serious or critical ones."""
    path = require_tool(str(AXE), "axe-core (tests/node/node_modules)")
    if not page.evaluate("typeof window.axe !== 'undefined'"):
        page.add_script_tag(content=Path(path).read_text(encoding="utf-8"))
    found = page.evaluate(f"""async () => {{
        const r = await axe.run({context}, {{resultTypes: ['violations']}});
        return r.violations.map(v => ({{id: v.id, impact: v.impact, help: v.help,
            nodes: v.nodes.slice(0, 5).map(n => n.target.join(' ') + ': ' + n.failureSummary)}}));
    }}""")
    return [v for v in found if v["impact"] in SEVERE]


def describe(violations: list[dict[str, Any]]) -> str:
    """One line per violation and its first nodes, for an assertion message."""
    return "\n".join(f"{v['impact']} {v['id']}: {v['help']} · " + " | ".join(v["nodes"]) for v in violations)
