"""The hub's report limiter on a fake clock: a client's refused ops are said (a ``status`` and a log line) at most
``Limits.reports_per_s`` times a second after a burst of twice that; the rest are held back, counted, and the next
report that goes out says how many ("and N more not reported"). With the default 5 a second, a report is due
every 0.2 s.

The clock is ``time.monotonic`` as :mod:`mrsched.rosbridge.limits` sees it, replaced for the test: nothing here
sleeps or depends on the machine's load (tests/rosbridge/test_abuse.py checks the same limiter on a live server).
"""

from __future__ import annotations

import asyncio
import json
import logging
import re
from types import SimpleNamespace

import pytest

from mrsched.rosbridge import limits as limits_module
from mrsched.rosbridge.clients import Clients
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.limits import Limits

HELD = re.compile(r" \(and (\d+) more not reported\)$")


class FakeClock:
    """Seconds that move only when the test says so."""

    def __init__(self) -> None:
        self.now = 1000.0

    def monotonic(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += seconds


@pytest.fixture
def clock(monkeypatch) -> FakeClock:
    fake = FakeClock()
    monkeypatch.setattr(limits_module, "time", SimpleNamespace(monotonic=fake.monotonic))
    return fake


def statuses(conn) -> list[dict]:
    """The status messages waiting in ``conn``'s queue (taken out of it)."""
    out = []
    while conn.queue:
        payload, _ = conn.queue.popleft()
        msg = json.loads(payload)
        if msg.get("op") == "status":
            out.append(msg)
    conn.queued_bytes = conn.queued_frames = 0
    conn._keys.clear()
    return out


def held_count(text: str) -> int:
    m = HELD.search(text)
    return int(m.group(1)) if m else 0


def listening(clients: Clients):
    conn = clients.connect()
    conn.status_level, conn.level_set = "error", True
    return conn


def test_a_burst_then_one_report_per_window_with_the_count_held_back(clock, caplog):
    clients = Clients(Limits(), loop=lambda: None)  # reports_per_s = 5: one report per 0.2 s, a burst of 10
    conn = listening(clients)
    caplog.set_level(logging.DEBUG, logger="mrsched.rosbridge.hub")

    for i in range(25):  # all at one instant: the burst goes out, the other 15 are held back
        clients.refuse(conn, "error", f"bad frame {i}")
    sent = statuses(conn)
    assert [s["msg"] for s in sent] == [f"bad frame {i}" for i in range(10)]
    assert conn.unreported == 15

    clock.advance(0.19)  # inside the window: still held back, and counted
    clients.refuse(conn, "error", "bad frame 25")
    assert statuses(conn) == [] and conn.unreported == 16

    clock.advance(0.01)  # the window is over: one report, carrying the count of those held back
    clients.refuse(conn, "error", "bad frame 26")
    (report,) = statuses(conn)
    assert report == {"op": "status", "level": "error", "msg": "bad frame 26 (and 16 more not reported)"}
    assert conn.unreported == 0

    clients.refuse(conn, "error", "bad frame 27")  # the same instant: the next window has not begun
    assert statuses(conn) == [] and conn.unreported == 1

    clock.advance(0.2)
    clients.refuse(conn, "error", "bad frame 28", mid="m28")
    assert statuses(conn) == [{"op": "status", "level": "error", "msg": "bad frame 28 (and 1 more not reported)",
                               "id": "m28"}]

    # every log line is a report that went out, with the same text; nothing held back is lost from the count
    lines = [r.getMessage() for r in caplog.records
             if r.name == "mrsched.rosbridge.hub" and "bad frame" in r.getMessage()]
    assert len(lines) == 12
    assert lines[-1] == f"client {conn.id}: bad frame 28 (and 1 more not reported)"
    assert len(lines) + sum(held_count(t) for t in lines) + conn.unreported == 29


def test_a_quiet_client_gets_back_at_most_the_burst(clock):
    clients = Clients(Limits(), loop=lambda: None)
    conn = listening(clients)
    for _ in range(10):
        clients.refuse(conn, "error", "x")
    assert len(statuses(conn)) == 10

    clock.advance(3600.0)  # an hour of silence refills the burst, no more
    for _ in range(12):
        clients.refuse(conn, "error", "y")
    sent = statuses(conn)
    assert [s["msg"] for s in sent] == ["y"] * 10
    assert conn.unreported == 2

    clock.advance(1.0)  # one second at 5 a second: five reports, the first says the 2 held back
    for _ in range(7):
        clients.refuse(conn, "error", "z")
    assert [s["msg"] for s in statuses(conn)] == ["z (and 2 more not reported)"] + ["z"] * 4
    assert conn.unreported == 2


@pytest.mark.parametrize(("rate", "window"), [(2.0, 0.5), (10.0, 0.1), (0.5, 2.0)])
def test_the_window_follows_limits_reports_per_s(clock, rate, window):
    clients = Clients(Limits(reports_per_s=rate), loop=lambda: None)
    conn = listening(clients)
    burst = int(2 * rate)
    for _ in range(burst + 3):
        clients.refuse(conn, "error", "e")
    assert len(statuses(conn)) == burst and conn.unreported == 3

    clock.advance(window * 0.95)
    clients.refuse(conn, "error", "e")
    assert statuses(conn) == [] and conn.unreported == 4

    clock.advance(window * 0.05 + 1e-9)
    clients.refuse(conn, "error", "e")
    assert [s["msg"] for s in statuses(conn)] == ["e (and 4 more not reported)"]


def test_held_back_reports_are_counted_for_a_client_that_hears_no_status(clock, caplog):
    """The limiter counts what was not *reported* (logged), whether or not the client listens to statuses."""
    clients = Clients(Limits(), loop=lambda: None)
    conn = clients.connect()  # status level "none" by default: it hears nothing, the log still gets lines
    caplog.set_level(logging.DEBUG, logger="mrsched.rosbridge.hub")
    for _ in range(13):
        clients.refuse(conn, "error", "unheard")
    assert statuses(conn) == []
    clock.advance(0.2)
    clients.refuse(conn, "error", "unheard")
    lines = [r.getMessage() for r in caplog.records if "unheard" in r.getMessage()]
    assert len(lines) == 11 and lines[-1].endswith("unheard (and 3 more not reported)")


def test_the_hub_reports_a_flood_of_unreadable_frames_per_window(clock):
    """End to end through Hub.receive: frames it cannot read are answered (unsolicited) at the report rate."""
    hub = Hub()
    conn = hub.connect()

    async def flood(n: int) -> None:
        for _ in range(n):
            await hub.receive(conn, "{not json")

    asyncio.run(flood(40))
    first = statuses(conn)
    assert len(first) == 10 and all(s["level"] == "error" and held_count(s["msg"]) == 0 for s in first)
    assert conn.unreported == 30

    clock.advance(0.2)
    asyncio.run(flood(2))
    (second,) = statuses(conn)
    assert held_count(second["msg"]) == 30
    assert conn.unreported == 1
