# Every drop point at one simulated time.
std_msgs/Header header
DropPointState[] drops
