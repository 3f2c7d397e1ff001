# An operator override a drop point applied: who asked (pin or order) and when, the robot and task served, and
# what the scheduler itself would have served (base_robot -1: it would have idled).
float64 t
string who
string what
uint32 drop
uint32 robot
int32 task
uint32 group
int32 base_robot
int32 base_task
bool overrode
float64 commanded_t
# for an order: its κ and the services it has left (-1: until cleared)
int32[] kappa
int32 remaining
