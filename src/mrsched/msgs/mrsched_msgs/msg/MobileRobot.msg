# One mobile robot M_i as the supervisor console shows it.
# id is 0-based; name is the paper's (M1, M2, ...); group is the index of its group Ψ.
uint32 id
string name
uint32 group
# its cell (x = column, y = row)
int32 x
int32 y
# continuous = true (the kinematic model): where it is between cells, in cell units (px = column, py = row),
# and its heading theta (rad; 0 faces +x, pi/2 faces +y, down the rows). false (the grid): px, py = x, y; theta 0
bool continuous
float64 px
float64 py
float64 theta
# idle, to_pickup, loading, to_drop, in_bay, serving, returning, ... (RobotState labels)
string state
# the task it carries out and the drop point it serves it at (-1: none)
int32 task
int32 drop
# its queue of allocated tasks, in order
uint32 queued
int32[] queue
bool broken
# moves one cell every this many steps (1: normal speed)
uint32 slow_every
