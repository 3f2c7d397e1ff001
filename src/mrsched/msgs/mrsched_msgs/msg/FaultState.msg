# Faults now (topic /mrsched/faults): broken robots, slowed robots, closed drop points, blocked cells, and every
# fault so far.
float64 t
int32[] broken
SlowRobot[] slow
int32[] closed_drops
Cell[] blocked_cells
FaultEvent[] log
