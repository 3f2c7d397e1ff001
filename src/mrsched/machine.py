"""What machine a benchmark ran on: CPU, cores, memory, Python, git revision — recorded beside every result."""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path


def machine_info() -> dict[str, str | int]:
    """A small JSON-able description of this machine and checkout."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = ""
    try:
        kb = int(Path("/proc/meminfo").read_text().split()[1])
        mem = f"{kb / 1024 / 1024:.1f} GiB"
    except (OSError, ValueError, IndexError):
        pass
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).parent, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        rev = ""
    return {"cpu": cpu, "cores": os.cpu_count() or 1, "memory": mem, "python": platform.python_version(),
            "platform": platform.platform(), "git": rev or "unknown"}


def machine_line() -> str:
    """The machine as one line for a table caption."""
    m = machine_info()
    return f"{m['cpu']}, {m['cores']} cores, {m['memory']}, Python {m['python']}, git {m['git']}"
