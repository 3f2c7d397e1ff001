# The drop-point scheduler's state (topic /mrsched/scheduler): its name, its group order κ (one for every drop
# point, or one per drop point), the bandit's per-group estimates and the true demand p (empty when hidden, as in
# study mode). Empty arrays mean the scheduler has none.
string name
int32[] kappa
GroupOrder[] kappa_by_drop
float64[] estimates
float64[] true_p
bool hidden
string[] groups
# the operator's pending overrides, one entry per drop point, and how many were applied so far
PendingOverrides[] pending
uint32 applied
