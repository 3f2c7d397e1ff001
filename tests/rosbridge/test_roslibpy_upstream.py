"""roslibpy's own test suite (tests/ of its sdist from PyPI, fetched by scripts/setup-tests.sh) against our
server: every test that needs no ROS installation, i.e. nothing but a rosbridge server.

One test needs a ROS 1 rosbridge and is left out, with its reason (NEEDS_ROS). Upstream's CI runs ROS nodes
beside rosbridge, which two tests use; here Python on the hub plays them: ``/fibonacci``
(``example_interfaces/action/Fibonacci``, the ROS 2 demo action server) and tf2_web_republisher's
``/republish_tfs`` over a tree with the one frame ``world``. The upstream tests dial port 9090;
``roslibpy_redirect`` sends them to our server's port. Upstream's CI runs the suite once per transport; here
the twisted run is whole and the asyncio run has the tests the twisted one skips (``TRANSPORTS`` below makes it
whole too). Each group of test files runs in its own process against its own server, all at the same time (the
tests mostly sleep), so the whole takes about as long as its slowest group.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import xml.etree.ElementTree as ET
from importlib.metadata import version
from pathlib import Path

import pytest

from mrsched.rosbridge.hub import Hub, ServiceError
from mrsched.rosbridge.rosapi import install_rosapi
from mrsched.rosbridge.server import ServerThread, create_app
from servertools import ARTIFACTS, require_tool

HERE = Path(__file__).resolve().parent
NEEDS_ROS = {
    "tests/ros1/test_actionlib.py::test_action_preemt":
        "ROS 1 only: reads the cancel's GoalID stamp as ROS 1's {secs, nsecs}, which a ROS 1 rosbridge fills "
        "in from the type; ours is the ROS 2 edition (builtin_interfaces/Time {sec, nanosec})",
}
GROUPS = (  # about equally long (seconds of sleeps in the tests)
    "tests/ros1/test_actionlib.py",
    "tests/ros1/test_service.py tests/test_transport.py tests/test_ws_headers.py",
    "tests/ros1/test_core.py tests/ros1/test_param.py tests/ros1/test_ros.py tests/ros1/test_rosapi.py "
    "tests/ros1/test_tf.py tests/ros1/test_topic.py",
    "tests/ros2/test_actions.py tests/ros2/test_action_client.py tests/ros2/test_core.py",
    "tests/ros2/test_ros.py tests/ros2/test_rosapi.py tests/ros2/test_topic.py",
)
# Upstream's CI runs the suite once per transport (autobahn binds one async framework per process). Here the
# twisted run is whole; of the asyncio run, by default only the tests the twisted run must skip (the asyncio
# protocol's), to keep the suite fast; MRSCHED_ROSLIBPY_TRANSPORTS=twisted,asyncio runs both whole.
TRANSPORTS = tuple(os.environ.get("MRSCHED_ROSLIBPY_TRANSPORTS", "twisted").split(","))
RUNS = tuple((group, transport) for transport in TRANSPORTS for group in GROUPS)
if "asyncio" not in TRANSPORTS:
    RUNS += (("tests/test_transport.py", "asyncio"),)


def upstream_dir() -> Path:
    """The unpacked sdist (``$MRSCHED_ROSLIBPY_SRC``, else test-artifacts/roslibpy-<installed version>)."""
    src = os.environ.get("MRSCHED_ROSLIBPY_SRC") or str(ARTIFACTS / f"roslibpy-{version('roslibpy')}")
    require_tool(src if (Path(src) / "tests" / "ros2").is_dir() else None,
                 f"roslibpy's test suite (its sdist unpacked in {src})")
    return Path(src)


def fibonacci(args: dict, goal) -> dict:
    """``example_interfaces/action/Fibonacci`` as the ROS 2 demo server does it: one feedback per number."""
    order = args.get("order")
    if isinstance(order, bool) or not isinstance(order, int) or not 0 <= order <= 100:
        raise ServiceError(f"order must be an integer in 0..100, got {order!r}")
    seq = [0, 1]
    for _ in range(1, order):
        if goal.wait_cancel(0.25):
            break
        seq.append(seq[-1] + seq[-2])
        goal.feedback({"partial_sequence": list(seq)})
    return {"sequence": seq[: order + 1]}


class TfRepublisher:
    """tf2_web_republisher's ``/republish_tfs`` over a transform tree of one frame, ``world``: each request gets
    its own topic, on which the transforms of the asked frames that the tree has go out at the asked rate."""

    IDENTITY = {"translation": {"x": 0.0, "y": 0.0, "z": 0.0}, "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}

    def __init__(self, hub: Hub, stop: threading.Event) -> None:
        self.hub, self.stop, self.count = hub, stop, 0

    def republish(self, args: dict, ctx) -> dict:
        target = str(args.get("target_frame", "")).lstrip("/")
        rate = float(args.get("rate") or 10.0)
        if target != "world" or not 0 < rate <= 100:
            raise ServiceError(f"unknown target frame {target!r} (the tree has 'world') or bad rate {rate!r}")
        self.count += 1
        topic = f"/tf_repub_{self.count}"
        frames = [f.lstrip("/") for f in args.get("source_frames", []) if f.lstrip("/") == "world"]
        msg = {"transforms": [{"header": {"frame_id": target}, "child_frame_id": f, "transform": self.IDENTITY}
                              for f in frames]}
        self.hub.advertise(topic, "tf2_web_republisher/TFArray")
        threading.Thread(target=self._publish, args=(topic, msg, 1.0 / rate), daemon=True).start()
        return {"topic_name": topic}

    def _publish(self, topic: str, msg: dict, period: float) -> None:
        while not self.stop.wait(period):
            self.hub.publish(topic, msg)


def _server(stop: threading.Event) -> ServerThread:
    hub = Hub()
    install_rosapi(hub, open_params=True)  # roslibpy's Param test writes without a token, as on a plain rosbridge
    hub.advertise_action("/fibonacci", "example_interfaces/action/Fibonacci", fibonacci)
    hub.advertise_service("/republish_tfs", "tf2_web_republisher/RepublishTFs", TfRepublisher(hub, stop).republish)
    return ServerThread(create_app(hub, static_dir=False), hub).start()


def _outcomes(xml: Path) -> dict[str, str]:
    out = {}
    for case in ET.parse(xml).iter("testcase"):
        path = case.get("classname", "").replace(".", "/")
        name = f"{path}.py::{case.get('name')}"
        kinds = {child.tag for child in case}
        out[name] = ("failed" if kinds & {"failure", "error"} else "skipped" if "skipped" in kinds else "passed")
    return out


def test_roslibpy_upstream_suite_passes_against_our_server(tmp_path):
    src = upstream_dir()
    stop = threading.Event()
    servers = [_server(stop) for _ in RUNS]
    procs = []
    try:
        for i, ((group, transport), srv) in enumerate(zip(RUNS, servers, strict=True)):
            env = dict(os.environ, MRSCHED_ROSBRIDGE_PORT=str(srv.port), ROSLIBPY_TRANSPORT=transport,
                       PYTHONPATH=os.pathsep.join(filter(None, [str(HERE), os.environ.get("PYTHONPATH")])))
            deselect = [a for k in NEEDS_ROS if k.split("::")[0] in group.split() for a in ("--deselect", k)]
            cmd = [sys.executable, "-m", "pytest", "-p", "roslibpy_redirect", "-p", "no:cacheprovider", "-q",
                   "--timeout=60", f"--junitxml={tmp_path / f'{i}.xml'}", *group.split(), *deselect]
            procs.append(subprocess.Popen(cmd, cwd=src, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                          text=True))
        logs = [p.communicate(timeout=240)[0] for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        stop.set()
        for srv in servers:
            srv.stop()
    outcomes: dict[str, str] = {}
    for i, (_, transport) in enumerate(RUNS):
        outcomes.update({f"{k} ({transport})": v for k, v in _outcomes(tmp_path / f"{i}.xml").items()})
    failed = sorted(k for k, v in outcomes.items() if v == "failed")
    skipped = sorted(k for k, v in outcomes.items() if v == "skipped")
    passed = sum(v == "passed" for v in outcomes.values())
    print(f"roslibpy {version('roslibpy')} upstream: {passed} passed, {len(failed)} failed, {len(skipped)} skipped, "
          f"{len(NEEDS_ROS)} left out (need ROS 1)")
    assert not failed, (failed, "\n".join(log[-3000:] for log in logs))
    # only the asyncio-protocol tests skip, in the twisted run (the asyncio run has them)
    assert all("test_transport.py" in k and k.endswith("(twisted)") for k in skipped), skipped
    for k in skipped:
        assert outcomes[k.replace("(twisted)", "(asyncio)")] == "passed", k
    assert passed >= 54 * len(TRANSPORTS), (passed, logs)


@pytest.mark.parametrize("order, want", [(0, [0]), (1, [0, 1]), (4, [0, 1, 1, 2, 3])])
def test_the_stand_in_fibonacci_node_answers_as_the_demo_does(order, want):
    class Goal:
        def wait_cancel(self, s):
            return False

        def feedback(self, v):
            pass

    assert fibonacci({"order": order}, Goal()) == {"sequence": want}
