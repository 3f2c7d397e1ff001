"""Supervisor console smoothness: state message rate, sizes and server queue depths of a live run (issue 6).

Starts ``mrsched serve --scenario paper --speed 20`` in a subprocess, subscribes like the supervisor page does
(every state topic) with a fast client and, optionally, a slow one that reads a message every 0.5 s, and over
``--duration`` wall seconds measures per-topic message rates and sizes at the fast client and the server's
outgoing queue depths (reported by the server itself on /mrsched/metrics). Prints a table and the machine.

    python benchmarks/supervisor_rate.py [--duration 30] [--speed 20] [--planner astar] [--no-slow-client]
"""

from __future__ import annotations

import argparse
import json
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from mrsched.machine import machine_info

TOPICS = ("robots", "robots/poses", "drops", "scheduler", "metrics", "overrides")


def subscribe_all(ws) -> None:
    for t in TOPICS:
        ws.send(json.dumps({"op": "subscribe", "topic": f"/mrsched/{t}"}))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--speed", type=float, default=20.0)
    ap.add_argument("--planner", default="astar")
    ap.add_argument("--scheduler", default="darts")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-slow-client", action="store_true")
    ap.add_argument("--slow-read-s", type=float, default=0.5, help="The slow client reads one message per this.")
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="mrsched-suprate-"))
    cmd = [sys.executable, "-m", "mrsched", "serve", "--port", "0", "--db", str(tmp / "s.sqlite"), "--token", "t",
           "--scenario", "paper", "--planner", args.planner, "--scheduler", args.scheduler, "--tasks", "200",
           "--seed", str(args.seed), "--speed", str(args.speed), "--paused", "--log-level", "warning"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        url = None
        deadline = time.monotonic() + 30
        while url is None and time.monotonic() < deadline:
            m = re.search(r"rosbridge v2 at (ws://\S+)", proc.stdout.readline())
            url = m.group(1) if m else None
        if url is None:
            print("server did not start", file=sys.stderr)
            return 1
        ws = connect(url, max_size=None, open_timeout=10).__enter__()
        subscribe_all(ws)
        stop = threading.Event()
        slow_got = [0]
        slow_closed: list[str] = []

        def slow_reader() -> None:
            # Small socket buffers and a one-frame client queue, so the backlog shows in the server, not the OS.
            host, port = url.removeprefix("ws://").rstrip("/").rsplit(":", 1)
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            sock.connect((host, int(port)))
            # No client keepalive: its pongs would queue behind the unread data and time the client out.
            with connect(url, sock=sock, max_size=None, max_queue=1, open_timeout=10, ping_interval=None) as s:
                subscribe_all(s)
                while not stop.is_set():
                    try:
                        s.recv(timeout=1.0)
                        slow_got[0] += 1
                    except TimeoutError:
                        continue
                    except ConnectionClosed as e:
                        slow_closed.append(str(e))
                        return
                    time.sleep(args.slow_read_s)

        slow = None if args.no_slow_client else threading.Thread(target=slow_reader, daemon=True)
        if slow:
            slow.start()
        time.sleep(0.5)
        ws.send(json.dumps({"op": "call_service", "id": "r", "service": "/mrsched/resume", "args": {"token": "t"}}))
        counts: dict[str, list[tuple[float, int]]] = defaultdict(list)
        metrics: list[tuple[float, dict]] = []
        t0 = time.monotonic()
        end = t0 + args.duration
        while (now := time.monotonic()) < end:
            try:
                raw = ws.recv(timeout=max(0.01, end - now))
            except TimeoutError:
                break
            msg = json.loads(raw)
            if msg.get("op") != "publish":
                continue
            topic = msg["topic"].removeprefix("/mrsched/")
            counts[topic].append((time.monotonic(), len(raw)))
            if topic == "metrics":
                metrics.append((time.monotonic() - t0, msg["msg"]))
        stop.set()
        ws.close()
        if slow:
            slow.join(5)
    finally:
        proc.terminate()
        proc.wait(10)

    print(f"# supervisor_rate: paper scenario, {args.planner}/{args.scheduler}, speed {args.speed:g}×, "
          f"{args.duration:g} s wall, seed {args.seed}")
    for k, v in machine_info().items():
        print(f"- {k}: {v}")
    print()
    print("Rates at the fast client after its first second; server figures as the server itself reports them.")
    print()
    print("| topic | messages | rate (Hz) | min gap (ms) | max gap (ms) | mean size (B) | max size (B) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for t in TOPICS:
        rows = [r for r in counts.get(t, []) if r[0] - t0 >= 1.0]  # skip the latched copies on subscribing
        if len(rows) < 2:
            print(f"| /mrsched/{t} | {len(rows)} | – | – | – | – | – |")
            continue
        ts = [r[0] for r in rows]
        gaps = [(b - a) * 1000 for a, b in zip(ts, ts[1:], strict=False)]
        rate = (len(ts) - 1) / (ts[-1] - ts[0])
        sizes = [r[1] for r in rows]
        print(f"| /mrsched/{t} | {len(rows)} | {rate:.2f} | {min(gaps):.0f} | {max(gaps):.0f} | "
              f"{statistics.mean(sizes):,.0f} | {max(sizes):,} |")
    if metrics:
        half = args.duration / 2
        first = [m["queues"]["max"] for s, m in metrics if s < half]
        second = [m["queues"]["max"] for s, m in metrics if s >= half]
        last = metrics[-1][1]
        sim_adv = last["t"] - metrics[0][1]["t"]
        wall_adv = metrics[-1][0] - metrics[0][0]
        print()
        print("| server | value |")
        print("|---|---:|")
        print(f"| connections | {last['queues']['connections']} |")
        print(f"| longest outgoing queue, first half (max) | {max(first, default=0)} |")
        print(f"| longest outgoing queue, second half (max) | {max(second, default=0)} |")
        print(f"| total queued at the end | {last['queues']['total']} |")
        print(f"| messages replaced/dropped (all clients) | {last['queues']['dropped']} |")
        print(f"| slow client: messages read | {slow_got[0]} |")
        print(f"| slow client: disconnected | {slow_closed[0] if slow_closed else 'no'} |")
        print(f"| effective speed (sim s / wall s) | {sim_adv / wall_adv:.2f} |" if wall_adv > 0 else "")
        print(f"| max lag (sim s) | {max(m['lag_s'] for _, m in metrics):.2f} |")
        print(f"| tasks done at the end | {last.get('tasks_done')} / {last.get('tasks')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
