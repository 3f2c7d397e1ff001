"""``mrsched run --bag``: the CLI records the run it prints, and refuses a bad path before running."""

from __future__ import annotations

import json
import subprocess
import sys


def mrsched(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, timeout=300,
                          cwd=cwd)


def test_run_bag_records_the_printed_run(tmp_path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag = tmp_path / "r.mcap"
    out = mrsched("run", "--tasks", "6", "--seed", "2", "--format", "json", "--out", str(tmp_path / "o"),
                  "--bag", str(bag))
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[0])
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        metrics = [c for c in reader.connections if c.topic == "/mrsched/ros/metrics"]
        last = None
        for conn, _, raw in reader.messages(connections=metrics):
            last = reader.deserialize(raw, conn.msgtype)
    assert counts["/mrsched/ros/poses"] == summary["sim_time_s"] + 1
    assert last.tasks_done == 6 and abs(last.dapi - summary["dapi"]) < 0.01


def test_run_refuses_a_bad_bag_before_running(tmp_path):
    for args, words in ((["--bag", str(tmp_path / "x.txt")], "must end in .mcap"),
                        (["--bag", str(tmp_path / "no" / "x.mcap")], "does not exist"),
                        (["--bag", str(tmp_path / "x.mcap"), "--trace"], "cannot be combined with --trace")):
        out = mrsched("run", "--tasks", "3", "--out", str(tmp_path / "o"), *args)
        assert out.returncode == 2 and words in out.stderr, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists(), "nothing ran"
