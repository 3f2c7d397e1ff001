# A set of transforms (ROS 2 tf2_msgs/TFMessage).
geometry_msgs/TransformStamped[] transforms
