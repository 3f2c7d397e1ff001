"""What machine a benchmark ran on: CPU, cores, memory, Python, OS, git revision — recorded beside every result."""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path

_HERE = Path(__file__).resolve().parent


def _git_rev() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=_HERE).stdout.strip()
        # Results that benchmarks themselves write (docs/results) do not make the code "uncommitted".
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ":(top)",
                                ":(top,exclude)docs/results"], capture_output=True, text=True, timeout=5,
                               cwd=_HERE).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (rev + (" (uncommitted changes in tree)" if dirty else "")) if rev else "unknown"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _memory() -> str:
    try:
        kb = int(Path("/proc/meminfo").read_text().split()[1])
    except (OSError, ValueError, IndexError):
        return "unknown"
    return f"{kb / 1024 / 1024:.1f} GiB"


def _engine() -> str:
    """Which planning engine this process's domains use: a stale or missing native build silently halves the speed
    of every planner, so a timing must say it ran on the pure-Python engine."""
    from mrsched.planning import engine

    if os.environ.get(engine.ENV, "") == "1":
        return f"pure Python ({engine.ENV}=1)"
    if engine.available():
        return "native"
    return "pure Python: the native build is " + ("stale" if "stale" in engine.why_not() else "missing")


def machine_info() -> dict[str, str]:
    """A small JSON-able description of this machine and checkout."""
    return {"CPU": _cpu_model(), "cores": str(os.cpu_count() or 1), "memory": _memory(),
            "Python": platform.python_version(), "OS": f"{platform.system()} {platform.release()}",
            "git": _git_rev(), "planning engine": _engine()}


def machine_line() -> str:
    """The machine as one line for a table caption."""
    m = machine_info()
    return (f"{m['CPU']}, {m['cores']} cores, {m['memory']}, Python {m['Python']}, {m['OS']}, git {m['git']}, "
            f"planning engine {m['planning engine']}")
