# The run's metrics so far (docs/design.md §2): sums over completed tasks, lower is better.
std_msgs/Header header
uint32 tasks
uint32 released
uint32 tasks_done
float64 completion_s
float64 waiting_s
float64 dapi
float64 mean_completion_s
float64 mean_waiting_s
uint32 waiting_now
uint32 collisions
uint32 blocked_moves
uint32 fallbacks
uint32 replans
