# A task the operator assigned by hand: to which robot, from which robot (-1: it was held, in no queue), and the
# allocator's own choice.
float64 t
string who
string what
int32 task
int32 robot
int32 base_robot
int32 from_robot
bool overrode
float64 commanded_t
