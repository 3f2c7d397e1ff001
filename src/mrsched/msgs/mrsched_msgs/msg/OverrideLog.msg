# The operator's overrides and commands (topic /mrsched/overrides): overrides applied at drop points, every
# command, hand assignments applied, tasks held for the operator, and the allocation override's state.
float64 t
AppliedOverride[] applied
Command[] commands
TaskAssignment[] assigned
int32[] held
AllocationPending allocation
