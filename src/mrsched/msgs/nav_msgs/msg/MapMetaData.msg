# How an occupancy grid lies in the world.
builtin_interfaces/Time map_load_time
# metres per cell
float32 resolution
# cells
uint32 width
uint32 height
# where cell (0, 0) is, in the map frame
geometry_msgs/Pose origin
