"""The rosbridge hub under abuse (issue 21): another client's /rosapi/get_time latency and the server's RSS.

Each scenario starts its own ``mrsched serve --scenario paper --paused`` (so the live run's typed topics make
``/rosapi/topics_and_raw_types`` a reply of tens of KB) in a subprocess and runs one attack while a *probe*
client calls ``/rosapi/get_time`` back to back (10 ms apart). The probe goes on until a call started after the
attack ended has come back (the server caught up), at least ``--after`` seconds. Scenarios:

* ``idle``: no attack, ``--seconds`` s (what the probe sees on this machine as loaded as it is now);
* ``fragments``: 40,000 ``fragment`` ops with ``total: 10^9`` and empty ``data``, sent as fast as possible;
* ``tiny-fragments``: 100 × ``call_service /rosapi/topics_and_raw_types`` with ``fragment_size: 1`` from a
  client that never reads its socket;
* ``publish``: a publish flood at ``--rate`` msg/s (3,700) for ``--seconds`` s to a topic one client reads;
* ``fanout``: 200 clients subscribed to one topic that another client publishes 1 KB messages on at 50 msg/s.

``--src DIR`` runs the server from another source tree, e.g. the code before the fix::

    git archive 892b2a8 src | tar -x -C /tmp/mrsched-892b2a8
    python benchmarks/hub_abuse.py --src /tmp/mrsched-892b2a8/src --label "before (892b2a8)"
    python benchmarks/hub_abuse.py --label after

Prints a table (p50/p99/max of the probe in ms, the server's RSS at the start and its peak) and the machine.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from websockets.sync.client import connect

from mrsched.machine import machine_info

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = ("idle", "fragments", "tiny-fragments", "publish", "fanout")


class Server:
    """``mrsched serve`` in a subprocess, its URL and its RSS."""

    def __init__(self, src: Path) -> None:
        self.tmp = Path(tempfile.mkdtemp(prefix="mrsched-abuse-"))
        env = dict(os.environ, PYTHONPATH=str(src))
        cmd = [sys.executable, "-m", "mrsched", "serve", "--port", "0", "--db", str(self.tmp / "s.sqlite"),
               "--token", "t", "--scenario", "paper", "--paused", "--log-level", "critical"]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
        self.url = None
        deadline = time.monotonic() + 60
        while self.url is None and time.monotonic() < deadline:
            m = re.search(r"rosbridge v2 at (ws://\S+)", self.proc.stdout.readline())
            self.url = m.group(1) if m else None
        if self.url is None:
            self.stop()
            raise RuntimeError("server did not start")
        self.peak = self.start_rss = self.rss()
        self._stop = threading.Event()
        self._sampler = threading.Thread(target=self._sample, daemon=True)
        self._sampler.start()

    def rss(self) -> float:
        try:
            for line in Path(f"/proc/{self.proc.pid}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
        except OSError:
            pass
        return 0.0

    def _sample(self) -> None:
        while not self._stop.wait(0.05):
            self.peak = max(self.peak, self.rss())

    def stop(self) -> None:
        if hasattr(self, "_stop"):
            self._stop.set()
        self.proc.terminate()
        try:
            self.proc.wait(20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(10)


class Probe:
    """Another client calling /rosapi/get_time back to back; each call's latency, and when it started."""

    def __init__(self, url: str, timeout: float) -> None:
        self.ws = connect(url, max_size=None, open_timeout=30).__enter__()
        self.timeout = timeout
        self.calls: list[tuple[float, float]] = []  # (start, latency)
        self.failed = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        i = 0
        while not self._stop.is_set():
            i += 1
            t0 = time.monotonic()
            try:
                self.ws.send(json.dumps({"op": "call_service", "id": f"p{i}", "service": "/rosapi/get_time"}))
                while True:
                    m = json.loads(self.ws.recv(timeout=max(0.01, self.timeout - (time.monotonic() - t0))))
                    if m.get("id") == f"p{i}":
                        break
            except Exception:
                self.failed += 1
                if time.monotonic() - t0 < self.timeout:  # a closed socket: stop probing
                    self.calls.append((t0, time.monotonic() - t0))
                    return
            self.calls.append((t0, time.monotonic() - t0))
            time.sleep(0.01)

    def caught_up(self, since: float) -> bool:
        return any(start >= since for start, _ in self.calls)

    def stop(self) -> list[float]:
        self._stop.set()
        self._thread.join(self.timeout + 5)
        self.ws.close()
        return [lat for _, lat in self.calls]


# ------------------------------------------------------------------------------------------------ attacks
def attack_fragments(url: str, args) -> str:
    with connect(url, max_size=None, open_timeout=30) as ws:
        for i in range(40_000):
            ws.send(json.dumps({"op": "fragment", "id": "f", "data": "", "num": i, "total": 1_000_000_000}))
    return "40,000 pieces, total 10^9, empty data"


def attack_tiny_fragments(url: str, args) -> str:
    ws = connect(url, max_size=None, max_queue=1, open_timeout=30, ping_interval=None).__enter__()
    for i in range(100):
        ws.send(json.dumps({"op": "call_service", "id": f"b{i}", "service": "/rosapi/topics_and_raw_types",
                            "fragment_size": 1}))
    attack_tiny_fragments.keep = ws  # never read, never closed until the scenario ends
    return "100 calls, fragment_size 1, never read"


def attack_publish(url: str, args) -> str:
    got = [0]
    stop = threading.Event()
    with connect(url, max_size=None, open_timeout=30) as listener, \
            connect(url, max_size=None, open_timeout=30) as ws:
        listener.send(json.dumps({"op": "subscribe", "topic": "/flood"}))

        def read() -> None:
            while not stop.is_set():
                try:
                    listener.recv(timeout=0.5)
                    got[0] += 1
                except TimeoutError:
                    continue
                except Exception:
                    return

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        time.sleep(0.3)
        ws.send(json.dumps({"op": "advertise", "topic": "/flood", "type": "std_msgs/String"}))
        n = int(args.rate * args.seconds)
        t0 = time.monotonic()
        for i in range(n):
            ws.send(json.dumps({"op": "publish", "topic": "/flood", "msg": {"data": f"m{i}"}}))
            ahead = t0 + (i + 1) / args.rate - time.monotonic()
            if ahead > 0.002:
                time.sleep(ahead)
        sent_s = time.monotonic() - t0
        time.sleep(1.0)
        stop.set()
        reader.join(5)
    return f"{n:,} msgs at {n / sent_s:,.0f}/s; the listener got {got[0]:,}"


def attack_fanout(url: str, args) -> str:
    from websockets.asyncio.client import connect as aconnect

    async def main() -> str:
        clients = [await aconnect(url, max_size=None, open_timeout=60) for _ in range(200)]
        got = [0]

        async def read(c) -> None:
            try:
                async for _ in c:
                    got[0] += 1
            except Exception:
                return

        for c in clients:
            await c.send(json.dumps({"op": "subscribe", "topic": "/fanout"}))
        readers = [asyncio.create_task(read(c)) for c in clients]
        pub = await aconnect(url, max_size=None, open_timeout=60)
        await pub.send(json.dumps({"op": "advertise", "topic": "/fanout", "type": "std_msgs/String"}))
        await asyncio.sleep(0.5)
        n = int(50 * args.seconds)
        body = "x" * 1000
        for i in range(n):
            await pub.send(json.dumps({"op": "publish", "topic": "/fanout", "msg": {"data": f"{i}:{body}"}}))
            await asyncio.sleep(1 / 50)
        await asyncio.sleep(1.0)
        for c in [*clients, pub]:
            await c.close()
        for r in readers:
            r.cancel()
        return f"200 subscribers × {n} msgs of 1 KB at 50/s; {got[0]:,} delivered"

    return asyncio.run(main())


def attack_idle(url: str, args) -> str:
    time.sleep(args.seconds)
    return f"no attack for {args.seconds:g} s"


ATTACKS = {"idle": attack_idle, "fragments": attack_fragments, "tiny-fragments": attack_tiny_fragments,
           "publish": attack_publish, "fanout": attack_fanout}


def _attack(name: str, url: str, args, notes) -> None:
    try:
        note = ATTACKS[name](url, args)
    except Exception as e:  # the old server may close the attacker: say so
        note = f"attacker stopped: {type(e).__name__}: {e}"[:120]
    notes.put(note)
    kept = getattr(attack_tiny_fragments, "keep", None)
    if kept is not None:  # the never-reading client stays until the probe is done
        time.sleep(args.after)


def run_scenario(name: str, args) -> dict:
    server = Server(Path(args.src))
    try:
        probe = Probe(server.url, args.timeout)
        time.sleep(1.0)
        result: dict = {}

        notes = multiprocessing.get_context("fork").Queue()
        # the attacker is a process of its own: in this one it would hold the GIL the probe's client needs
        th = multiprocessing.get_context("fork").Process(target=_attack, args=(name, server.url, args, notes),
                                                         daemon=True)
        t_start = time.monotonic()
        th.start()
        th.join(args.timeout * 3)
        ended = time.monotonic()
        if th.is_alive():
            th.kill()
        result["note"] = notes.get(timeout=5) if not notes.empty() else "attack did not finish"
        deadline = ended + args.timeout
        while time.monotonic() < max(ended + args.after, 0) or (
                not probe.caught_up(ended) and time.monotonic() < deadline):
            time.sleep(0.05)
        lat = sorted(probe.stop())
        q = statistics.quantiles(lat, n=100, method="inclusive") if len(lat) >= 2 else [lat[0]] * 99
        return {"scenario": name, "note": result.get("note", "attack did not finish"), "probes": len(lat),
                "failed": probe.failed, "p50_ms": q[49] * 1000, "p99_ms": q[98] * 1000, "max_ms": lat[-1] * 1000,
                "rss_start_mb": server.start_rss, "rss_peak_mb": server.peak,
                "attack_s": ended - t_start}
    finally:
        server.stop()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", default=str(REPO / "src"), help="Source tree the server runs from (PYTHONPATH).")
    ap.add_argument("--label", default="this tree")
    ap.add_argument("--only", default=",".join(SCENARIOS), help=f"Comma-separated: {', '.join(SCENARIOS)}.")
    ap.add_argument("--rate", type=float, default=3700.0, help="Publish flood rate (msg/s).")
    ap.add_argument("--seconds", type=float, default=5.0, help="Publish flood and fan-out duration (s).")
    ap.add_argument("--after", type=float, default=2.0, help="Probe at least this long after an attack (s).")
    ap.add_argument("--timeout", type=float, default=180.0, help="Give up on one probe call after this (s).")
    ap.add_argument("--json", type=Path, help="Also write the rows here.")
    args = ap.parse_args()
    names = [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = [n for n in names if n not in ATTACKS]
    if unknown:
        print(f"hub_abuse: --only: unknown scenario {unknown[0]!r} (one of {', '.join(SCENARIOS)})",
              file=sys.stderr)
        return 2
    load_before = os.getloadavg()
    rows = [run_scenario(n, args) for n in names]
    load_after = os.getloadavg()

    print(f"# hub_abuse: {args.label} (server from {args.src})")
    for k, v in machine_info().items():
        print(f"- {k}: {v}")
    print(f"- load average (1/5/15 min): before {' '.join(f'{x:.1f}' for x in load_before)}, "
          f"after {' '.join(f'{x:.1f}' for x in load_after)} (the machine is shared: re-measure on a quiet one)")
    print()
    print("Another client's /rosapi/get_time during each attack (ms), and the server's RSS (MB).")
    print()
    print("| attack | probes | p50 | p99 | max | RSS start | RSS peak | growth | attack |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|")
    for r in rows:
        fail = f" ({r['failed']} failed)" if r["failed"] else ""
        print(f"| {r['scenario']} | {r['probes']}{fail} | {r['p50_ms']:.1f} | {r['p99_ms']:.1f} | "
              f"{r['max_ms']:,.0f} | {r['rss_start_mb']:.0f} | {r['rss_peak_mb']:.0f} | "
              f"{r['rss_peak_mb'] - r['rss_start_mb']:+.0f} | {r['note']} |")
    if args.json:
        args.json.write_text(json.dumps({"label": args.label, "rows": rows, "machine": machine_info(),
                                         "load": [load_before, load_after]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
