"""The supervisor's wire vocabulary: topic names and their typed messages' types, the service type, the speed range."""

from __future__ import annotations

import math
from typing import Any

from mrsched.errors import InputError
from mrsched.rosbridge.hub import Hub

MIN_SPEED = 0.1
MAX_SPEED = 1000.0  # 1×–100× is the console's range; more is accepted for tests and demos
STATE_TOPICS = ("robots", "robots/poses", "drops", "scheduler", "metrics", "overrides", "faults")
STATIC_TOPICS = ("map", "map/grid")
TYPES = {  # ROS 2 spelling, as /rosapi/topics_and_raw_types gives them (definitions in mrsched/msgs)
    "robots": "mrsched_msgs/msg/FleetState",
    "robots/poses": "geometry_msgs/msg/PoseArray",
    "drops": "mrsched_msgs/msg/DropState",
    "scheduler": "mrsched_msgs/msg/SchedulerState",
    "metrics": "mrsched_msgs/msg/RunMetrics",
    "overrides": "mrsched_msgs/msg/OverrideLog",
    "faults": "mrsched_msgs/msg/FaultState",
    "map": "mrsched_msgs/msg/WarehouseMap",
    "map/grid": "nav_msgs/msg/OccupancyGrid",
}
SERVICE_TYPE = "mrsched_msgs/SupervisorCommand"


def check_speed(speed: Any) -> float:
    """A speed factor as a float in [MIN_SPEED, MAX_SPEED]; InputError otherwise."""
    try:
        s = float(speed)
    except (TypeError, ValueError):
        raise InputError(f"speed must be a number, got {speed!r}", where="--speed") from None
    if not (MIN_SPEED <= s <= MAX_SPEED) or math.isnan(s):
        raise InputError(f"speed must be in [{MIN_SPEED:g}, {MAX_SPEED:g}], got {speed!r}", where="--speed")
    return s


def queue_depths(hub: Hub) -> dict[str, int]:
    """The hub's outgoing queues right now (from ``Hub.stats()``): the longest, the total, the dropped count."""
    queues = hub.stats()["queues"].values()
    return {
        "connections": len(queues),
        "max": max((q["depth"] for q in queues), default=0),
        "total": sum(q["depth"] for q in queues),
        "dropped": sum(q["dropped"] for q in queues),
    }
