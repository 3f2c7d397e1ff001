# Poses in one frame, at one time.
std_msgs/Header header
Pose[] poses
