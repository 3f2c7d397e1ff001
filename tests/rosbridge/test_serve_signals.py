"""``mrsched serve`` stopped by SIGINT or SIGTERM: the server shuts down, the study database (and a bag, a live
run) are closed, one line says what was kept, and the exit code is 130 or 143 (issue 21)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest
from websockets.sync.client import connect


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_serve_stops_on_a_signal_with_one_line_and_its_code(tmp_path, sig, code):
    db = tmp_path / "s.sqlite"
    proc = subprocess.Popen([sys.executable, "-m", "mrsched", "serve", "--port", "0", "--db", str(db),
                             "--log-level", "warning"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        for line in proc.stdout:
            if "rosbridge v2 at " in line:
                url = line.split("rosbridge v2 at ")[1].strip()
                break
        assert url
        deadline = time.monotonic() + 30
        while True:  # once it answers, uvicorn's signal handling is in place
            try:
                with connect(url, open_timeout=2):
                    break
            except OSError:
                assert time.monotonic() < deadline, "the server never answered"
                time.sleep(0.2)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    lines = [ln for ln in err.strip().splitlines() if "stopped by" in ln]
    assert lines == [f"mrsched serve: stopped by {sig.name}; kept the study database {db}"]
    assert db.is_file()
