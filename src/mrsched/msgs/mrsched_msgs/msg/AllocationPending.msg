# The allocation override's state: the hold window for arriving tasks (0: off) and the hand assignments waiting
# for their task's next offer (task i goes to robot robots[i]).
float64 hold_s
int32[] tasks
int32[] robots
