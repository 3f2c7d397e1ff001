"""Crash-safe bags: ``kill -9`` of ``mrsched run --bag`` keeps every message up to the last flush, readable
with mcap's standard reader, and ``mrsched bag recover`` makes a complete, indexed file of it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

FLUSH_EVERY_S = 10


def mrsched(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, timeout=300)


def read_all(path: Path) -> list[tuple[str, int, int, bytes]]:
    """(topic, log time, sequence, data) of every message, read with the standard reader."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        return [(c.topic, m.log_time, m.sequence, bytes(m.data))
                for _, c, m in make_reader(f).iter_messages(log_time_order=False)]


def flushed_seconds(path: Path) -> int:
    """How many distinct simulated seconds of poses the file holds now (0 while it is unreadable)."""
    try:
        return len({t for topic, t, _, _ in read_all(path) if topic.endswith("/poses")})
    except Exception:  # noqa: BLE001 - a file being written may be caught between two writes
        return 0


@pytest.fixture(scope="module")
def killed(tmp_path_factory) -> tuple[Path, Path]:
    """A run killed with SIGKILL once its bag holds at least three flushed chunks."""
    d = tmp_path_factory.mktemp("killed")
    bag = d / "x.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "mrsched", "run", "--tasks", "400", "--seed", "3",
                             "--out", str(d / "o"), "--bag", str(bag)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    part = None
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            parts = list(d.glob("x.mcap.*.part"))
            if parts and flushed_seconds(parts[0]) > 3 * FLUSH_EVERY_S:
                part = parts[0]
                break
            time.sleep(0.3)
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)  # only this process
        proc.wait(timeout=60)
    assert part is not None, f"the run ended or stalled before its bag had flushed chunks: {proc.stderr.read()!r}"
    assert proc.returncode == -signal.SIGKILL
    assert not bag.exists()  # nothing half-written at the target
    return bag, part


def test_standard_reader_reads_a_killed_bag_up_to_its_last_flush(killed):
    bag, part = killed
    msgs = read_all(part)
    seconds = sorted({t for topic, t, _, _ in msgs if topic.endswith("/poses")})
    assert len(seconds) > 3 * FLUSH_EVERY_S
    assert seconds == list(range(0, seconds[-1] + 1, 1_000_000_000))  # every second up to the last flush
    assert [s for _, _, s, _ in msgs] == list(range(len(msgs)))  # in order, none missing
    with part.open("rb") as f:  # the default call too: log-time order, no summary so read linearly
        from mcap.reader import make_reader

        assert sum(1 for _ in make_reader(f).iter_messages()) == len(msgs)


def test_recover_writes_an_indexed_bag_with_every_message_read(killed, tmp_path):
    from mcap.reader import make_reader

    bag, part = killed
    out = mrsched("bag", "recover", str(part), "--out", str(tmp_path / "r.mcap"))
    assert out.returncode == 0, out.stderr
    n = len(read_all(part))
    assert f"recovered {n} messages" in out.stdout
    with (tmp_path / "r.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
        assert summary is not None and summary.statistics.message_count == n
        assert summary.chunk_indexes
    assert read_all(tmp_path / "r.mcap") == read_all(part)


def test_recover_ignores_a_torn_tail_and_defaults_to_the_bag_name(killed, tmp_path):
    from mcap.reader import make_reader

    _, part = killed
    data = part.read_bytes()
    torn = tmp_path / "y.mcap.abc123.part"
    torn.write_bytes(data[: len(data) - 5000])  # into the last chunk
    out = mrsched("bag", "recover", str(torn))
    assert out.returncode == 0, out.stderr
    assert "torn tail" in out.stdout
    with (tmp_path / "y.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
    kept = read_all(tmp_path / "y.mcap")
    assert 0 < summary.statistics.message_count == len(kept) < len(read_all(part))
    assert kept == read_all(part)[: len(kept)]


def test_recover_refuses_a_file_that_is_not_an_mcap(tmp_path):
    for name, content in (("a.mcap", b"hello, this is not a bag\n"), ("b.mcap", b""),
                          ("c.mcap", b"\x89MCAP0\r\n")):
        (tmp_path / name).write_bytes(content)
        out = mrsched("bag", "recover", str(tmp_path / name), "--out", str(tmp_path / f"out-{name}"))
        assert out.returncode == 2, (name, out.stderr)
        assert "not an MCAP file" in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
        assert not (tmp_path / f"out-{name}").exists()
    out = mrsched("bag", "recover", str(tmp_path / "missing.mcap"))
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_sigint_keeps_the_part_file_readable_and_recoverable(tmp_path):
    from mcap.reader import make_reader

    bag = tmp_path / "x.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "mrsched", "run", "--tasks", "400", "--seed", "3",
                             "--out", str(tmp_path / "o"), "--bag", str(bag)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            parts = list(tmp_path.glob("x.mcap.*.part"))
            if parts and flushed_seconds(parts[0]) > FLUSH_EVERY_S:
                break
            time.sleep(0.3)
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGINT)  # only this process
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert ".part file is left as recorded" in err
    (part,) = tmp_path.glob("x.mcap.*.part")
    assert not bag.exists()
    msgs = read_all(part)
    with part.open("rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == len(msgs) > 0
    out = mrsched("bag", "recover", str(part))
    assert out.returncode == 0, out.stderr
    assert f"recovered {len(msgs)} messages" in out.stdout and read_all(bag) == msgs
