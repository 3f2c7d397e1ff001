"""Hash tasks.csv of paper × {astar, cbs, ecbs} × {fcfs, rm, mi, darts} × seeds 0–2.

A refactoring that claims to change no result is checked by running this before and after it:
``python scripts/results_hashes.py --out hashes.json`` then ``--check hashes.json``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

PLANNERS = ("astar", "cbs", "ecbs")
SCHEDULERS = ("fcfs", "rm", "mi", "darts")
SEEDS = (0, 1, 2)


def run_one(key: tuple[str, str, int]) -> tuple[str, str]:
    """Run one cell with the default options and return (name, sha256 of tasks.csv)."""
    from mrsched.sim import SimConfig, Simulation, write_run

    planner, scheduler, seed = key
    result = Simulation(SimConfig(scenario="paper", planner=planner, scheduler=scheduler, tasks=200,
                                  seed=seed)).run()
    with tempfile.TemporaryDirectory() as d:
        write_run(Path(d), result)
        digest = hashlib.sha256((Path(d) / "tasks.csv").read_bytes()).hexdigest()
    return f"{planner}/{scheduler}/{seed}", digest


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, help="write the hashes here (JSON)")
    ap.add_argument("--check", type=Path, help="compare against these recorded hashes")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    keys = [(p, s, seed) for p in PLANNERS for s in SCHEDULERS for seed in SEEDS]
    with ProcessPoolExecutor(args.workers) as ex:
        hashes = dict(ex.map(run_one, keys))
    if args.out:
        args.out.write_text(json.dumps(hashes, indent=1, sort_keys=True) + "\n")
    if args.check:
        want = json.loads(args.check.read_text())
        bad = [k for k in want if hashes.get(k) != want[k]]
        for k in sorted(hashes):
            print(f"{k:24s} {hashes[k][:16]} {'ok' if hashes[k] == want.get(k) else 'DIFFERS'}")
        print(f"{len(want) - len(bad)} of {len(want)} tasks.csv identical")
        return 1 if bad else 0
    for k in sorted(hashes):
        print(f"{k:24s} {hashes[k]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
