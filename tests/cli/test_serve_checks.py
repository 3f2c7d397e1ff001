"""``mrsched serve``: numeric options checked before anything starts (help and check agree), a bad --host named."""

from __future__ import annotations

import re
import socket
import subprocess
import sys

import pytest

from mrsched.live.topics import MAX_SPEED, MIN_SPEED


def serve(tmp_path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrsched", "serve", "--port", "0", "--db",
                           str(tmp_path / "s.sqlite"), *args], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("args, needle", [
    (["--speed", "5000"], "--speed"),
    (["--speed", "0"], "--speed"),
    (["--speed", "nan"], "--speed"),
    (["--scenario", "paper", "--speed", "5000"], "--speed"),
    (["--tasks", "0"], "--tasks"),
    (["--seed", "-1"], "--seed"),
    (["--host", "999.1.1.1"], "--host 999.1.1.1"),
    (["--host", "no such host"], "--host no such host"),
])
def test_bad_serve_options_are_one_line_exit_2_before_serving(tmp_path, args, needle):
    p = serve(tmp_path, *args)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert len(p.stderr.strip().splitlines()) == 1 and needle in p.stderr, p.stderr
    assert "--port" not in p.stderr and p.stdout == ""
    assert not (tmp_path / "s.sqlite").exists()


def test_an_address_this_machine_lacks_names_host(tmp_path):
    try:  # skip where 192.0.2.1 (TEST-NET-1, never assigned) can be bound, e.g. a sandbox without IPv4 checks
        s = socket.socket()
        s.bind(("192.0.2.1", 0))
        s.close()
        pytest.skip("this machine can bind 192.0.2.1")
    except OSError:
        pass
    p = serve(tmp_path, "--host", "192.0.2.1")
    assert p.returncode == 2 and "--host: cannot bind 192.0.2.1" in p.stderr, p.stderr


def test_help_states_the_range_the_check_applies(capsys, monkeypatch):
    from mrsched.cli import main

    monkeypatch.setenv("COLUMNS", "200")
    assert main(["serve", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    m = re.search(r"simulated seconds per wall second \(([\d.]+)–([\d.]+)", text)
    assert m is not None, text
    assert (float(m.group(1)), float(m.group(2))) == (MIN_SPEED, MAX_SPEED)
