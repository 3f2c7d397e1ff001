# The warehouse (topic /mrsched/map, latched once): the grid as rows of '.' (free) and '@' (blocked), the pickup
# stations, drop points, groups and robots, the scenario's name, its number of tasks and the service time.
uint32 width
uint32 height
string[] rows
PickupStation[] pickups
DropPointSite[] drops
RobotGroup[] groups
RobotInfo[] robots
string scenario
uint32 tasks
float64 service_time_s
