# A mobile robot's name and group.
uint32 id
string name
uint32 group
