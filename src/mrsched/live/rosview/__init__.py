"""The run as ROS 2 messages, for ROS tools: the message mapping and its publisher (:mod:`.mapping`, with the
markers of :mod:`.markers`) and MCAP bags of a run (:mod:`.bag`). It reads the simulation's view and imports
nothing of the console around it (live/), which uses it."""

from mrsched.live.rosview.mapping import (
    IDENTITY,
    PATH_TYPE,
    PER_SECOND,
    PREFIX,
    ROS_TYPES,
    STATIC,
    RosViewPublisher,
    attach_ros_view,
    drops_msg,
    metrics_msg,
    occupancy_msg,
    path_messages,
    path_msg,
    plans_msg,
    poses_msg,
    remaining_plans,
    robot_path_topic,
    static_messages,
    tf_msg,
    view_messages,
)

__all__ = ["IDENTITY", "PATH_TYPE", "PER_SECOND", "PREFIX", "ROS_TYPES", "STATIC", "RosViewPublisher",
           "attach_ros_view", "drops_msg", "metrics_msg", "occupancy_msg", "path_messages", "path_msg",
           "plans_msg", "poses_msg", "remaining_plans", "robot_path_topic", "static_messages", "tf_msg",
           "view_messages"]
