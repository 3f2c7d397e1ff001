# A point in time: whole seconds and nanoseconds since the epoch (here: since the run started).
int32 sec
uint32 nanosec
