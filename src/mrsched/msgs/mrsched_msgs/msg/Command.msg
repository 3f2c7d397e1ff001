# One operator command as the run logged it (what: pause, resume, speed, pin, order, clear, assign,
# hold_arrivals, move_task, break_robot, repair_robot, close_drop, open_drop, block_cells, unblock_cells), with
# the simulated second before which it took effect and the wall time. Fields a command does not use are -1, 0,
# empty. commands.json in a saved run holds the same entries.
float64 t
float64 wall
string what
string who
# the drop point, robot and task it names (-1: none; clear with drop -1 clears every drop point)
int32 drop
int32 robot
int32 task
# move_task and assign: the robot the task came from (-1: held)
int32 from_robot
# order: the group order κ and for how many services (-1: until cleared)
int32[] kappa
int32 services
# speed: the new speed; hold_arrivals: the hold window (s)
float64 speed
float64 seconds
# block_cells / unblock_cells: the cells
Cell[] cells
# break_robot: where its tasks went
Reallocation[] reallocated
