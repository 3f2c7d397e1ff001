# One drop point D_j as the supervisor console shows it.
uint32 id
string name
Cell[] bay
Cell[] base
# the transfer under way (none when the fixed-base robot is idle)
Transfer[<=1] serving
# the robots waiting in its bay, in arrival order
WaitingRobot[] queue
uint32 bay_free
bool down
# the scheduler's group order κ at this drop point (empty: the scheduler keeps none)
int32[] kappa
PendingOverrides pending
