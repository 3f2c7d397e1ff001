# Every mobile robot at simulated time t (topic /mrsched/robots).
float64 t
MobileRobot[] robots
