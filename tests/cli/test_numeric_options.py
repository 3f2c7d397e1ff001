"""Every numeric option is checked before work starts: one line naming the option, exit 2, nothing written."""

from __future__ import annotations

import subprocess
import sys

import pytest


def mrsched(*args: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120)


@pytest.mark.parametrize("args, flag", [
    (["plan", "--max-nodes", "-1"], "--max-nodes"),
    (["plan", "--max-nodes", "0"], "--max-nodes"),
    (["plan", "--time-limit", "0"], "--time-limit"),
    (["plan", "--agents", "0"], "--agents"),
    (["run", "--tasks", "0"], "--tasks"),
    (["run", "--seed", "-1"], "--seed"),
    (["run", "--time-limit", "inf"], "--time-limit"),
    (["run", "--time-limit", "nan"], "--time-limit"),
    (["run", "--planner", "ecbs", "--w", "0.9"], "--w"),
    (["bench", "--tasks", "-3"], "--tasks"),
    (["bench", "--workers", "0"], "--workers"),
    (["bench", "--time-limit", "inf"], "--time-limit"),
    (["bench", "--seeds", "3-1"], "--seeds"),
])
def test_bad_number_is_refused_before_any_work(tmp_path, movingai, args, flag):
    if args[0] == "plan":
        args = [*args, "--map", str(movingai / "random-32-32-20.map"),
                "--scen", str(movingai / "random-32-32-20-random-1.scen")]
    p = mrsched(*args, cwd=tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert len(p.stderr.strip().splitlines()) == 1 and flag in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert p.stdout == "" and list(tmp_path.iterdir()) == []
