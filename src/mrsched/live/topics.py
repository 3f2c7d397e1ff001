"""The supervisor's wire vocabulary: topic names and types, the service type, the speed range and its check."""

from __future__ import annotations

import math
from typing import Any

from mrsched.errors import InputError
from mrsched.rosbridge.hub import Hub

MIN_SPEED = 0.1
MAX_SPEED = 1000.0  # 1×–100× is the console's range; more is accepted for tests and demos
STATE_TOPICS = ("robots", "robots/poses", "drops", "scheduler", "metrics", "overrides", "faults")
STATIC_TOPICS = ("map", "map/grid")
TYPES = {
    "robots": "mrsched_msgs/FleetState",
    "robots/poses": "geometry_msgs/PoseArray",
    "drops": "mrsched_msgs/DropState",
    "scheduler": "mrsched_msgs/SchedulerState",
    "metrics": "mrsched_msgs/RunMetrics",
    "overrides": "mrsched_msgs/OverrideLog",
    "faults": "mrsched_msgs/FaultState",
    "map": "mrsched_msgs/WarehouseMap",
    "map/grid": "nav_msgs/OccupancyGrid",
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
