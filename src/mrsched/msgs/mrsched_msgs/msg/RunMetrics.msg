# The live run's metrics and status (topic /mrsched/metrics), docs/design.md §2: sums over completed tasks,
# lower is better; means are 0 until a task is done.
float64 t
uint32 tasks
uint32 tasks_done
float64 completion_s
float64 waiting_s
float64 dapi
float64 dapi_task
float64 mean_completion_s
float64 mean_waiting_s
float64 mean_dapi
float64 makespan_s
float64 throughput_per_h
uint32 released
uint32 waiting_now
uint32 collisions
uint32 fallbacks
# running, paused, finished or error (then error says why)
string status
string error
float64 speed
float64 lag_s
string scenario
string planner
string scheduler
int64 seed
float64 rate_hz
uint32 ticks
# where the run was saved ("" not yet)
string saved_to
QueueDepths queues
MetricsPoint[] history
