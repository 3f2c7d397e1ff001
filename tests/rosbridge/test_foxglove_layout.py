"""docs/foxglove-layout.json shows what the run publishes: every topic and message path it names exists."""

from __future__ import annotations

import json
import re
from pathlib import Path

from mrsched.live.rosview import PREFIX, ROS_TYPES
from mrsched.rosbridge.msgdefs import packaged

LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove-layout.json"


def _leaves(layout) -> list[str]:
    if isinstance(layout, str):
        return [layout]
    return _leaves(layout["first"]) + _leaves(layout["second"])


def _resolve(path: str) -> None:
    """``/topic.field.sub`` names a topic of the ROS view and fields of its type (AssertionError if not)."""
    m = re.fullmatch(r"(/[\w/]+?)(?:\.([\w.]+))?", path)
    assert m, path
    topic, fields = m.group(1), m.group(2)
    name = topic.removeprefix(PREFIX + "/")
    assert topic.startswith(PREFIX + "/") and name in ROS_TYPES, f"{path}: no such topic"
    d = packaged().require(ROS_TYPES[name])
    for part in (fields.split(".") if fields else []):
        f = next((f for f in d.fields if f.name == part), None)
        assert f is not None, f"{path}: {d.name} has no field {part}"
        d = packaged().require(f.type) if not f.builtin else d


def test_layout_panels_exist_and_name_only_published_topics_and_fields():
    cfg = json.loads(LAYOUT.read_text())
    panels = cfg["configById"]
    assert sorted(_leaves(cfg["layout"])) == sorted(panels)
    three_d = next(v for k, v in panels.items() if k.startswith("3D!"))
    for topic in three_d["topics"]:
        _resolve(topic)
    assert {"/mrsched/ros/markers", "/mrsched/ros/markers/static", "/mrsched/ros/map"} <= {
        t for t, v in three_d["topics"].items() if v["visible"]}
    paths = [p["value"] for k, v in panels.items() if k.startswith("Plot!") for p in v["paths"]]
    paths += [v["topicPath"] for k, v in panels.items() if k.startswith("RawMessages!")]
    assert len(paths) >= 6
    for p in paths:
        _resolve(p)
