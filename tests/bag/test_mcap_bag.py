"""MCAP bags of runs: read back with rosbags (an independent implementation) and with mcap's ROS 2 decoder."""

from __future__ import annotations

from pathlib import Path

import pytest

from bagtools import trace
from mrsched.errors import InputError
from mrsched.live.rosview.bag import BagRecorder, check_bag_path, record_run
from mrsched.sim import SimConfig, Simulation

VARYING = ("wall_s", "planner_time_s")
POSES = "/mrsched/ros/poses"


@pytest.fixture(scope="module")
def paper_bag(tmp_path_factory):
    """A 200-task paper run recorded as an MCAP bag."""
    cfg = SimConfig(scenario="paper", planner="astar", scheduler="darts", tasks=200, seed=0)
    path = tmp_path_factory.mktemp("bag") / "paper.mcap"
    result = record_run(Simulation(cfg), path)
    return cfg, path, result


def test_bag_holds_one_pose_array_per_simulated_second_equal_to_the_trace(paper_bag):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    cfg, path, result = paper_bag
    expected = trace(cfg)
    T = result.summary["sim_time_s"]
    assert sorted(expected) == list(range(T + 1))
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types[POSES] == "geometry_msgs/msg/PoseArray"
        assert counts[POSES] == T + 1
        for name in ("plans", "markers", "drops", "metrics"):
            assert counts[f"/mrsched/ros/{name}"] == T + 1, name
        assert counts["/mrsched/ros/map"] == 1 and counts["/mrsched/ros/markers/static"] == 1
        seen = []
        conns = [c for c in reader.connections if c.topic == POSES]
        for conn, log_ns, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            t = msg.header.stamp.sec
            assert log_ns == t * 1_000_000_000 and msg.header.frame_id == "map"
            got = [(int(p.position.x), int(p.position.y)) for p in msg.poses]
            assert [(p.position.x, p.position.y) for p in msg.poses] == [tuple(map(float, c)) for c in got]
            assert got == expected[t], f"poses at t={t}"
            seen.append(t)
    assert seen == list(range(T + 1))


def test_bag_decodes_with_mcaps_ros2_decoder_and_ends_with_the_runs_metrics(paper_bag):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    cfg, path, result = paper_bag
    last = {}
    n_markers = 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=["/mrsched/ros/metrics", "/mrsched/ros/markers/static", "/mrsched/ros/drops"]):
            assert channel.message_encoding == "cdr"
            last[channel.topic] = msg
            n_markers += channel.topic.endswith("static")
    metrics = last["/mrsched/ros/metrics"]
    s = result.summary
    assert metrics.tasks_done == s["tasks_done"] == 200 and metrics.tasks == 200
    assert metrics.completion_s == pytest.approx(s["completion_s"], abs=0.01)
    assert metrics.dapi == pytest.approx(s["dapi"], abs=0.01)
    assert metrics.header.stamp.sec == s["sim_time_s"]
    assert n_markers == 1 and {mk.ns for mk in last["/mrsched/ros/markers/static"].markers} >= {"walls", "stations"}
    assert [d.name for d in last["/mrsched/ros/drops"].drops] == ["D1", "D2", "D3"]


def test_recording_does_not_change_the_run(paper_bag):
    cfg, _, result = paper_bag
    plain = Simulation(cfg).run().summary
    strip = lambda s: {k: v for k, v in s.items() if k not in VARYING}  # noqa: E731
    assert strip(result.summary) == strip(plain)


@pytest.mark.parametrize("name, words", [("run.bag", "must end in .mcap"), ("nodir/run.mcap", "does not exist"),
                                         ("adir.mcap", "is a directory")])
def test_bad_bag_paths_are_refused_before_the_run(tmp_path, monkeypatch, name, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "adir.mcap").mkdir()
    with pytest.raises(InputError, match=words) as e:
        check_bag_path(Path(name))
    assert str(e.value).startswith("bag") and "\n" not in str(e.value)  # the library names its field
    with pytest.raises(InputError, match="^--bag"):
        check_bag_path(Path(name), field="--bag")  # the CLI maps it to its flag


def test_a_failed_run_leaves_no_file(tmp_path):
    sim = Simulation(SimConfig(tasks=5, seed=1))
    calls = {"n": 0}
    real_step = sim.step

    def failing_step():
        calls["n"] += 1
        if calls["n"] == 20:
            raise RuntimeError("boom")
        return real_step()

    sim.step = failing_step
    with pytest.raises(RuntimeError, match="boom"):
        record_run(sim, tmp_path / "r.mcap")
    assert list(tmp_path.iterdir()) == []


def test_recorder_observes_the_simulation_it_is_attached_to(tmp_path):
    sim = Simulation(SimConfig(tasks=3, seed=2))
    rec = sim.add_observer(BagRecorder(sim, tmp_path / "s.mcap"))
    assert sim.advance() == sim.t and sim.finished
    rec.close()
    assert rec.seconds == sim.t + 1 and (tmp_path / "s.mcap").stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.mcap"]
