"""The hub under abuse (issue 21): one client that floods, never reads or sends endless fragments must not stall
the others, and the server's memory stays bounded. Each attack runs while another client calls
``/rosapi/get_time`` over and over; the bound on its slowest call (``WAIT_S``) and on the memory grown
(``GROWTH_MB``) are generous, for a loaded 2-core CI machine: before the fix these attacks stalled the other
client for 19-67 s and grew the server by 850 MB. (Speed itself is measured in benchmarks/hub_abuse.py.)"""

from __future__ import annotations

import json
import threading
import time
from types import SimpleNamespace

import pytest

from mrsched.rosbridge.fragments import FragmentSets
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.limits import Limits, OriginPolicy, TokenBucket
from mrsched.rosbridge.rosapi import install_rosapi
from mrsched.rosbridge.server import ServerThread, create_app
from mrsched.rosbridge.wire import ProtocolError, norm_name
from servertools import TOKEN, RawClient

WAIT_S = 2.0
GROWTH_MB = 150.0


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return 0.0


class Prober:
    """Another client calling /rosapi/get_time back to back (on its own thread) while an attack runs."""

    def __init__(self, url: str) -> None:
        self.client = RawClient(url)
        self.waits: list[float] = []
        self.failures: list[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        i = 0
        while not self._stop.is_set():
            i += 1
            t0 = time.monotonic()
            try:
                ok = self.client.call("/rosapi/get_time", cid=f"p{i}", ).get("result")
            except Exception as e:  # a timeout (the server stalled) or a closed socket
                self.failures.append(repr(e))
                ok = False
            self.waits.append(time.monotonic() - t0)
            if not ok:
                self.failures.append(f"call {i} failed")
            time.sleep(0.01)

    def __enter__(self) -> Prober:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(10)
        self.client.close()

    def check(self) -> None:
        assert self.waits, "the other client made no call"
        assert not self.failures, self.failures[:3]
        assert max(self.waits) < WAIT_S, f"the other client waited {max(self.waits):.2f} s"


@pytest.fixture
def hub_server():
    """A bare rosbridge (rosapi, a 54 KB service reply like /rosapi/topics_and_raw_types on a live run)."""
    made = []

    def make(limits: Limits | None = None):
        hub = Hub(limits=limits)
        install_rosapi(hub, open_params=True)
        hub.advertise_service("/big", "x/Big", lambda args, ctx: {"data": "t" * 54_000})
        srv = ServerThread(create_app(hub, static_dir=False), hub).start()
        made.append(srv)
        return SimpleNamespace(url=srv.url, hub=hub, port=srv.port, srv=srv)

    yield make
    for srv in made:
        srv.stop()


def run_attack(server, attack) -> float:
    """Run ``attack()`` while another client probes; returns the MB the process grew."""
    before = rss_mb()
    with Prober(server.url) as probe:
        time.sleep(0.2)
        attack()
        time.sleep(0.5)
    probe.check()
    return rss_mb() - before


def test_fragment_flood_with_a_huge_total_and_empty_pieces(hub_server, hub_log):
    server = hub_server()
    bad = RawClient(server.url)

    def attack():
        for i in range(10_000):  # total 10^9, empty data: refused piece by piece, nothing stored
            bad.send({"op": "fragment", "id": "f", "data": "", "num": i, "total": 1_000_000_000})
        bad.send({"op": "call_service", "id": "caught-up", "service": "/rosapi/get_time"})
        bad.expect(lambda m: m.get("id") == "caught-up", timeout=60)  # the server has read every piece
        bad.send({"op": "set_level", "level": "error"})
        time.sleep(1.0)  # reports are rate-limited: the next one comes with the count of those held back
        bad.send({"op": "fragment", "id": "g", "data": "", "num": 0, "total": 1_000_000_000})
        st = bad.expect(lambda m: m.get("op") == "status" and "total" in m["msg"], timeout=30)
        assert st["level"] == "error"  # (whether held-back reports are counted in it depends on the 0.2 s window)

    assert run_attack(server, attack) < GROWTH_MB
    assert len(hub_log.errors()) < 1_000, "refusals are logged a few lines a second, not one per frame"
    bad.close()


def test_fragment_flood_within_the_bounds_stores_little(hub_server):
    server = hub_server(Limits(max_fragments=4096))
    bad = RawClient(server.url)
    lim = server.hub.limits

    def attack():
        for i in range(lim.max_fragments - 1):  # one message that never completes, empty pieces
            bad.send({"op": "fragment", "id": "f", "data": "", "num": i, "total": lim.max_fragments})
        for k in range(2 * lim.max_fragment_sets):  # many sets at once: the oldest go
            bad.send({"op": "fragment", "id": f"s{k}", "data": "x" * 100, "num": 0, "total": 2})
        assert bad.call("/rosapi/get_time", cid="me")["result"], "the sender itself is still served"

    assert run_attack(server, attack) < GROWTH_MB
    conn = next(iter(server.hub.clients))
    assert len(conn.fragments) <= lim.max_fragment_sets and conn.fragments.stored <= lim.max_message_bytes


def test_tiny_fragment_size_replies_never_read(hub_server):
    server = hub_server()
    bad = RawClient(server.url)  # its reader stops after 16 frames: the replies back up in the server

    def attack():
        for i in range(100):
            bad.send({"op": "call_service", "id": f"b{i}", "service": "/big", "fragment_size": 1})
        time.sleep(1.0)
        st = server.hub.stats()
        lim = server.hub.limits
        assert st["queued_frames"] <= lim.max_queue_frames and st["queued_bytes"] <= lim.max_queue_bytes

    assert run_attack(server, attack) < GROWTH_MB
    # each reply went in pieces of the floor, not of 1 character
    got = bad.expect(lambda m: m.get("op") == "fragment", timeout=10)
    assert len(got["data"]) == server.hub.limits.min_fragment_size
    bad.abort()


def test_publish_flood_is_rate_limited_with_a_warning(hub_server):
    server = hub_server(Limits(publish_rate=200, publish_burst=200))
    listener, bad = RawClient(server.url), RawClient(server.url)
    listener.send({"op": "subscribe", "topic": "/flood"})
    listener.call("/rosapi/get_time", cid="ready")
    sent = 6000

    def attack():
        t0 = time.monotonic()
        for i in range(sent):
            bad.send({"op": "publish", "topic": "/flood", "msg": {"i": i}})
        bad.call("/rosapi/get_time", cid="done")
        attack.elapsed = time.monotonic() - t0

    assert run_attack(server, attack) < GROWTH_MB
    warnings = [m for m in map(json.loads, bad.frames) if m.get("op") == "status"]
    assert warnings and warnings[0]["level"] == "warning" and "limit of 200 per second" in warnings[0]["msg"]
    got = [m for m in listener.quiet(1.0) if m.get("op") == "publish"]
    assert 0 < len(got) <= 200 + 200 * (attack.elapsed + 1.5) < sent


def test_call_flood_is_answered_with_result_false_over_the_rate():
    async def main():
        hub = Hub(limits=Limits(call_rate=1, call_burst=3))
        install_rosapi(hub)
        hub.attach_loop()
        conn = hub.connect()
        for i in range(6):
            await hub.receive(conn, json.dumps({"op": "call_service", "id": str(i), "service": "/rosapi/get_time"}))
        await asyncio.sleep(0.05)
        replies = [json.loads(t) for t, _ in conn.queue]
        answers = {m["id"]: m["result"] for m in replies if m["op"] == "service_response"}
        assert answers == {"0": True, "1": True, "2": True, "3": False, "4": False, "5": False}
        assert any(m["op"] == "status" and m["level"] == "warning" for m in replies)

    import asyncio

    asyncio.run(main())


def test_connection_cap(hub_server):
    from websockets.exceptions import InvalidStatus

    server = hub_server(Limits(max_connections=3))
    clients = [RawClient(server.url) for _ in range(3)]
    with pytest.raises(InvalidStatus):
        RawClient(server.url)
    clients.pop().close()
    deadline = time.monotonic() + 5
    while server.hub.connections >= 3 and time.monotonic() < deadline:
        time.sleep(0.02)
    again = RawClient(server.url)
    assert again.call("/rosapi/get_time")["result"]
    for c in [*clients, again]:
        c.close()


def _connect(url: str, origin: str | None):
    from websockets.sync.client import connect

    return connect(url, open_timeout=5, origin=origin)


def test_origin_allow_list(hub_server):
    from websockets.exceptions import InvalidStatus

    server = hub_server()
    for origin in (None, "http://localhost:3000", "http://127.0.0.1:8000", f"http://127.0.0.1:{server.port}",
                   "http://[::1]:1"):
        with _connect(server.url, origin) as ws:  # accepted
            ws.send(json.dumps({"op": "call_service", "id": "t", "service": "/rosapi/get_time"}))
            assert json.loads(ws.recv(timeout=5))["result"] is True
    for origin in ("http://evil.example.com", "null", "https://localhost.evil.example.com"):
        with pytest.raises(InvalidStatus):
            _connect(server.url, origin)
    server.hub.allow_origin("https://studio.foxglove.dev")
    with _connect(server.url, "https://studio.foxglove.dev"):
        pass


def test_origin_policy_own_origin_and_canonical_forms():
    p = OriginPolicy(("https://foxglove.dev:443/",))
    assert p.allowed("https://foxglove.dev") and not p.allowed("http://foxglove.dev")
    assert p.allowed("http://warehouse.lan:9090", "warehouse.lan:9090")  # the server's own pages
    assert not p.allowed("http://warehouse.lan:9091", "warehouse.lan:9090")
    assert not p.allowed("http://evil.example.com", "warehouse.lan:9090")
    assert p.allowed("http://[fe80::1]:9090", "[fe80::1]:9090")
    with pytest.raises(ValueError):
        p.allow("foxglove.dev")
    with pytest.raises(ValueError):
        p.allow("https://foxglove.dev/path")


def test_params_writes_need_the_token_and_are_bounded(make_server):
    server = make_server()
    c = RawClient(server.url)
    r = c.call("/rosapi/set_param", {"name": "p", "value": "1"})
    assert r["result"] is False and "token" in r["values"]
    r = c.call("/rosapi/delete_param", {"name": "p", "token": "wrong"}, cid="d")
    assert r["result"] is False and "invalid operator token" in r["values"]
    assert c.call("/rosapi/set_param", {"name": "p", "value": "1", "token": TOKEN}, cid="ok")["result"]
    big = json.dumps("x" * (server.hub.limits.max_param_bytes + 1))
    r = c.call("/rosapi/set_param", {"name": "q", "value": big, "token": TOKEN}, cid="big")
    assert r["result"] is False and "exceeds" in r["values"] and "/q" not in server.hub.params
    c.close()


def test_params_count_is_bounded():
    from mrsched.rosbridge.params import Params
    from mrsched.rosbridge.wire import ServiceError

    p = Params(Limits(max_params=2))
    p.set("/a", 1)
    p.set("/b", 2)
    p.set("/a", 3)  # replacing is fine
    with pytest.raises(ServiceError, match="limit"):
        p.set("/c", 4)
    p.delete("/a")
    p.set("/c", 4)
    assert sorted(p) == ["/b", "/c"]


def test_without_a_guard_params_are_read_only_unless_open():
    async def main():
        hub = Hub()
        install_rosapi(hub)
        hub.attach_loop()
        with pytest.raises(Exception, match="read-only"):
            await hub.call("/rosapi/set_param", {"name": "x", "value": "1"})
        assert (await hub.call("/rosapi/get_param", {"name": "x"}))["value"] == "null"

    import asyncio

    asyncio.run(main())


def test_bad_names_are_normalised_or_refused(live_hub_names):
    hub, conn, receive = live_hub_names
    assert norm_name("/mrsched/robots/") == norm_name("//mrsched//robots") == "/mrsched/robots"
    with pytest.raises(ProtocolError):
        norm_name("/" + "x" * 2000)
    for topic in ("/rosout", "rosout/", "/state/", "//state"):
        receive({"op": "advertise", "topic": topic, "type": "std_msgs/String"})
        receive({"op": "publish", "topic": topic, "msg": {"data": "fake"}})
    assert hub.advertisers("/state") == 1 and conn.advertised == set()
    assert [m["level"] for m in conn.statuses()].count("error") == 8


@pytest.fixture
def live_hub_names():
    import asyncio

    loop = asyncio.new_event_loop()
    hub = Hub()
    hub.advertise("/state", "std_msgs/String", exclusive=True)

    async def setup():
        hub.attach_loop()
        return hub.connect()

    conn = loop.run_until_complete(setup())
    loop.run_until_complete(hub.receive(conn, json.dumps({"op": "set_level", "level": "error"})))
    conn.statuses = lambda: [json.loads(t) for t, _ in conn.queue if json.loads(t).get("op") == "status"]

    def receive(msg):
        loop.run_until_complete(hub.receive(conn, json.dumps(msg)))

    yield hub, conn, receive
    loop.close()


def test_fragment_sets_are_bounded_linear_and_expire():
    lim = Limits(max_fragments=100, max_fragment_sets=2, max_message_bytes=10_000, fragment_timeout_s=5)
    fs = FragmentSets(lim)
    with pytest.raises(ProtocolError, match="total"):
        fs.add({"id": "a", "data": "", "num": 0, "total": 101})
    text, _ = fs.add({"id": "a", "data": "hel", "num": 1, "total": 2}, now=0.0)
    assert text is None and fs.stored == 3 + lim.fragment_overhead
    fs.add({"id": "a", "data": "he", "num": 1, "total": 2}, now=0.0)  # resent: replaces, not added
    assert fs.stored == 2 + lim.fragment_overhead
    text, _ = fs.add({"id": "a", "data": "", "num": 0, "total": 2}, now=0.0)
    assert text == "he" and fs.stored == 0 and len(fs) == 0
    # empty pieces cost their overhead: 10,000 bytes hold at most 156 of them across every set
    with pytest.raises(ProtocolError, match="exceeds"):
        for i in range(100):
            fs.add({"id": "b", "data": "", "num": i, "total": 100}, now=1.0)
            fs.add({"id": "c", "data": "", "num": i, "total": 100}, now=1.0)
    assert fs.stored <= lim.max_message_bytes
    # a third set drops the oldest; an old set expires
    fs = FragmentSets(lim)
    fs.add({"id": 1, "data": "x", "num": 0, "total": 2}, now=0.0)
    fs.add({"id": 2, "data": "x", "num": 0, "total": 2}, now=1.0)
    _, dropped = fs.add({"id": 3, "data": "x", "num": 0, "total": 2}, now=2.0)
    assert dropped == ["1"] and len(fs) == 2
    _, dropped = fs.add({"id": 4, "data": "x", "num": 0, "total": 2}, now=6.5)
    assert dropped == ["2"] and len(fs) == 2


def test_outgoing_queue_is_counted_in_bytes_and_frames():
    from mrsched.rosbridge.connection import Connection

    c = Connection("c1", Limits(max_queue_frames=10, max_queue_bytes=1000))
    c.push(tuple("x" * 10 for _ in range(6)))  # one reply of 6 frames
    assert (c.queued_frames, c.queued_bytes) == (6, 60)
    for i in range(5):  # droppable messages make way
        c.push(f"m{i}", ("pub", "/t"))
    assert not c.closed and c.queued_frames <= 10
    c.push(tuple("y" * 10 for _ in range(5)))  # replies past the bound: disconnected
    assert c.closed and c.queued_frames == 0 and "not reading" in c.close_reason
    c = Connection("c2", Limits(max_queue_bytes=1000))
    c.push("z" * 600)
    c.push("z" * 600)
    assert c.closed


def test_token_bucket():
    b = TokenBucket(rate=10, burst=5)
    now = b.stamp
    assert [b.take(now) for _ in range(6)] == [True] * 5 + [False]
    assert b.take(now + 0.11) and not b.take(now + 0.11)
    assert sum(b.take(now + 100) for _ in range(10)) == 5
    w = TokenBucket(rate=100, burst=2)  # wait(): the reader's pacing, the excess frames wait their turn
    t = w.stamp
    assert [round(w.wait(t), 3) for _ in range(4)] == [0.0, 0.0, 0.01, 0.02]


def test_limits_are_checked():
    with pytest.raises(ValueError, match="max_connections"):
        Limits(max_connections=0)


def test_serve_allow_origin(tmp_path):
    import subprocess
    import sys

    from websockets.exceptions import InvalidStatus

    bad = subprocess.run([sys.executable, "-m", "mrsched", "serve", "--allow-origin", "studio.foxglove.dev"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "--allow-origin" in bad.stderr
    proc = subprocess.Popen([sys.executable, "-m", "mrsched", "serve", "--port", "0", "--db",
                             str(tmp_path / "s.sqlite"), "--allow-origin", "https://studio.foxglove.dev"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url = None
        for line in proc.stdout:
            if "rosbridge v2 at " in line:
                url = line.split("rosbridge v2 at ")[1].strip()
                break
        assert url
        with _connect(url, "https://studio.foxglove.dev"):
            pass
        with pytest.raises(InvalidStatus):
            _connect(url, "https://evil.example.com")
    finally:
        proc.terminate()
        proc.wait(30)
