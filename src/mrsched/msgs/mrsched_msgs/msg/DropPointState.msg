# One drop point D_j: the fixed-base robot's transfer, the waiting bay and the robots held for a bay cell.
uint32 id
string name
# the robot being served ("" when the fixed-base robot is idle), its task and the transfer's times
string serving_robot
int32 serving_task
float64 transfer_start_s
float64 transfer_end_s
# 0..1 through the transfer
float64 transfer_progress
uint32 bay_cells
uint32 bay_free
# robots in the bay, in arrival order, and when each arrived
string[] waiting_robots
float64[] waiting_since_s
# loaded robots waiting for a bay cell, in request order
string[] holding_robots
bool down
