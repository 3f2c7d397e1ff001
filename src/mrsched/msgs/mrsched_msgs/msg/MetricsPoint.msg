# One point of the metrics history: at simulated time t, tasks done and the running means and Σ DAPI.
float64 t
uint32 tasks_done
float64 mean_completion_s
float64 mean_waiting_s
float64 dapi
