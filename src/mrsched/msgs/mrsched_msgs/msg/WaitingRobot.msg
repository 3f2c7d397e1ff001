# A mobile robot waiting in a drop point's bay: since when (simulated s) and for how long so far.
uint32 robot
string name
uint32 group
int32 task
float64 arrival_s
float64 waited_s
