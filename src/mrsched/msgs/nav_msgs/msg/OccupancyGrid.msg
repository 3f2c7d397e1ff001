# A 2-D grid map: row-major, starting at (0, 0); each cell 0..100 is the chance it is occupied, -1 unknown.
std_msgs/Header header
MapMetaData info
int8[] data
