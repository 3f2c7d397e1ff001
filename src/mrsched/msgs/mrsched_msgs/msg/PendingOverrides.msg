# What the operator has asked of a drop point and is not applied yet: robots pinned to be served next, in
# order, and a live group order (none, or one).
int32[] pins
OrderOverride[<=1] order
