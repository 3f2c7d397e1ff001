# One fault of the run: when it began and ended (simulated s; end_s -1 while it lasts), its kind (robot, drop,
# cell, slow), what it hit (M3, D1, cells), who caused it (source: random, scheduled, operator; who: the operator).
float64 t_s
float64 end_s
string kind
string target
string source
string who
# slow: one move every this many steps (0 otherwise)
uint32 every
# cell faults: the cells blocked and the robots that were inside them
Cell[] cells
int32[] robots_inside
