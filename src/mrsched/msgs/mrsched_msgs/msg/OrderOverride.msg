# An operator's group order κ for a drop point, for the next `remaining` services (-1: until cleared).
int32[] kappa
int32 remaining
