# A mobile robot's planned cells from its current one onwards, one per simulated second (x = column, y = row),
# with what it is doing.
string robot
uint32 group
string state
int32 task
geometry_msgs/Point[] cells
