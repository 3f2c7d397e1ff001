# A grid cell: x = column, y = row (0-based), as the console draws it.
int32 x
int32 y
