# Every drop point at simulated time t (topic /mrsched/drops).
float64 t
float64 service_time_s
DropPoint[] drops
