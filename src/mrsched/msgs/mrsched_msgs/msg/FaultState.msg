# Faults now (topic /mrsched/faults): broken robots, slowed robots, closed drop points, blocked cells, the latest
# faults (at most 50; faults.json of the saved run holds them all) and how many there have been.
float64 t
int32[] broken
SlowRobot[] slow
int32[] closed_drops
Cell[] blocked_cells
FaultEvent[] log
int32 log_total
