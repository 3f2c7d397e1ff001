"""Helpers of the human-on-the-loop tests (a uniquely named module: ``conftest`` is ambiguous to import)."""

from __future__ import annotations

import json
import logging
import os
import shutil
import threading
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
NODE_DIR = HERE / "node"
ARTIFACTS = REPO / "test-artifacts"
TOKEN = "operator-test-token"

def require_tool(path: str | None, what: str) -> str:
    """The tool's path; a missing tool fails when the set-up ran (or in CI), else skips the test."""
    if path and Path(path).exists():
        return path
    setup_ran = (NODE_DIR / "node_modules" / ".mrsched-setup-done").exists()
    if os.environ.get("CI") or setup_ran:
        pytest.fail(f"{what} is missing although scripts/setup-tests.sh ran (or CI is set)")
    pytest.skip(f"{what} missing; run scripts/setup-tests.sh")


class RawClient:
    """A raw ``websockets`` client: send text or binary frames, read JSON replies with a deadline."""

    def __init__(self, url: str) -> None:
        from websockets.sync.client import connect

        self.ws = connect(url, open_timeout=5, max_size=None).__enter__()
        self.frames: list[str | bytes] = []

    def send(self, obj, binary: bool = False) -> None:
        text = obj if isinstance(obj, str | bytes) else json.dumps(obj)
        if binary and isinstance(text, str):
            text = text.encode()
        self.ws.send(text)

    def recv(self, timeout: float = 3.0) -> dict:
        raw = self.ws.recv(timeout=timeout)
        self.frames.append(raw)
        return json.loads(raw)

    def expect(self, pred, timeout: float = 3.0) -> dict:
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no matching message")
            msg = self.recv(left)
            if pred(msg):
                return msg

    def quiet(self, timeout: float = 0.3) -> list[dict]:
        """Everything that arrives within ``timeout`` (expected: nothing)."""
        out = []
        try:
            while True:
                out.append(self.recv(timeout))
        except TimeoutError:
            return out

    def call(self, service: str, args=None, cid: str = "c1", **extra) -> dict:
        self.send({"op": "call_service", "id": cid, "service": service, "args": args or {}, **extra})
        return self.expect(lambda m: m.get("op") == "service_response" and m.get("id") == cid)

    def close(self) -> None:
        self.ws.close()

    def abort(self) -> None:
        """Drop the TCP connection without a close handshake (a client that died)."""
        import socket

        self.ws.socket.shutdown(socket.SHUT_RDWR)
        self.ws.socket.close()


class LogCapture(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.records: list[logging.LogRecord] = []
        self._mu = threading.Lock()

    def emit(self, record: logging.LogRecord) -> None:
        with self._mu:
            self.records.append(record)

    def errors(self) -> list[str]:
        with self._mu:
            return [r.getMessage() for r in self.records if r.levelno >= logging.ERROR]


def node_path() -> str:
    return require_tool(shutil.which("node"), "node")
