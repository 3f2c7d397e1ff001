# An orientation as a unit quaternion (x = y = z = 0, w = 1: no rotation).
float64 x
float64 y
float64 z
float64 w
