# A robot slowed down: it moves one cell every `every` steps.
uint32 robot
uint32 every
