# A fixed-base robot's transfer: the mobile robot it serves, that robot's group and task, start and end
# (simulated s) and how far it is (0..1).
uint32 robot
string name
uint32 group
int32 task
float64 start_s
float64 end_s
float64 progress
