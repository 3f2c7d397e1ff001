# Where a drop point is: its waiting bay and its fixed-base robot's cells.
uint32 id
string name
Cell[] bay
Cell[] base
