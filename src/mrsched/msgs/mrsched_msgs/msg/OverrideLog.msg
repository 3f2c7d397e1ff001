# The operator's overrides and commands (topic /mrsched/overrides): the latest overrides applied at drop points,
# commands and hand assignments applied (at most 50 of each; the saved run holds them all), how many there are in
# all, tasks held for the operator, and the allocation override's state.
float64 t
AppliedOverride[] applied
Command[] commands
TaskAssignment[] assigned
int32[] held
AllocationPending allocation
int32 applied_total
int32 commands_total
int32 assigned_total
