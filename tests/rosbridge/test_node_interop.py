"""roslib (npm) in Node against the server: the /mrsched/run action, a throttled subscription, a CBOR
subscription, a fragmented message, and message definitions parsed by @foxglove/rosmsg (tests/node/interop.mjs)."""

from __future__ import annotations

import json
import subprocess
import sys
from types import SimpleNamespace

import pytest

from mrsched.live.run_action import install_run_action
from mrsched.rosbridge.server import ServerThread
from mrsched.study.config import StudyConfig
from mrsched.study.server import build_study_server
from servertools import NODE_DIR, TOKEN, node_path, require_tool


def run_interop(server, sections: str, extra_topics: list[tuple[str, str]] = ()) -> dict:
    """Run tests/node/interop.mjs; ``extra_topics`` ([(topic, type)]) are checked by their message_details."""
    node = node_path()
    for pkg in ("roslib", "@foxglove/rosmsg", "ws"):
        if not (NODE_DIR / "node_modules" / pkg).is_dir():
            require_tool(None, f"npm package {pkg} (tests/node/node_modules)")
    proc = subprocess.run([node, str(NODE_DIR / "interop.mjs"), server.url, sections,
                           json.dumps([list(t) for t in extra_topics])], capture_output=True,
                          text=True, timeout=120, cwd=NODE_DIR)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """One run of the Node client for every test below (a server of its own: it lives as long as the module)."""
    built = build_study_server(tmp_path_factory.mktemp("interop") / "study.sqlite", StudyConfig(pace=200.0, seed=7),
                               TOKEN)
    install_run_action(built.hub)
    thread = ServerThread(built.app, built.hub).start()
    try:
        yield run_interop(SimpleNamespace(url=thread.url), "action,throttle,cbor,fragments,png,status")
    finally:
        thread.stop()
        built.store.close()


def test_roslib_action_gets_feedback_and_the_run_summary(report):
    res = report["action"]
    assert res["finished"] is True and res["tasks_done"] == 12
    out = subprocess.run([sys.executable, "-m", "mrsched", "run", "--format", "json", "--scheduler", "rm",
                          "--tasks", "12", "--seed", "4"], capture_output=True, text=True, timeout=300)
    cli = json.loads(out.stdout.strip().splitlines()[-1])
    varying = ("wall_s", "planner_time_s")
    got = json.loads(res["summary_json"])
    assert {k: v for k, v in got.items() if k not in varying} == {k: v for k, v in cli.items() if k not in varying}
    fb = report["action_feedback"]
    assert fb and fb[-1]["done"] == 12 and [f["done"] for f in fb] == sorted(f["done"] for f in fb)


def test_roslib_throttled_subscription_arrives_at_the_requested_rate(report):
    th = report["throttle"]
    times = [t for t, _ in th["arrivals"]]
    values = [v for _, v in th["arrivals"]]
    assert th["sent"] >= 40 and values[0] == 0 and values[-1] == th["sent"] - 1
    assert values == sorted(values) and len(values) < th["sent"] / 2
    span_s = (times[-1] - times[0]) / 1000
    rate = (len(times) - 1) / span_s
    assert 6.0 <= rate <= 10.5, f"{rate:.1f} messages/s for throttle_rate 100 ms"
    gaps = sorted(b - a for a, b in zip(times, times[1:], strict=False))
    assert gaps[len(gaps) // 2] >= 85, gaps


def test_roslib_cbor_subscription_decodes_to_what_was_published(report):
    cb = report["cbor"]
    assert cb["got"] == [cb["sent"]]


def test_roslib_reassembles_a_fragmented_message(report):
    fr = report["fragments"]
    assert fr["equal"] is True
    ops = fr["raw_ops"]
    assert set(ops) == {"fragment"} and len(ops) == -(-len(json.dumps({"op": "publish", "topic": "/interop/big",
                                                                        "msg": {"data": "x" * 5003}},
                                                                       separators=(",", ":"))) // 700)
    assert max(fr["raw_sizes"]) <= 700


def test_roslib_decodes_a_png_compressed_subscription(report):
    assert report["png"]["got"] == [report["png"]["sent"]]


def test_roslib_hears_status_messages_only_after_set_level(report):
    st = report["status"]
    assert st["before"] == 0
    assert [(s["level"], s["msg"]) for s in st["heard"] if "via" not in s] == [("error", "unknown op 'dance'")]
    assert [(s["level"], s["msg"]) for s in st["heard"] if s.get("via") == "status:s1"] == [
        ("warning", "unadvertise /interop/never: this client does not advertise it")]
