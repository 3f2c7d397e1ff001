# Every mobile robot's plan at one simulated time.
std_msgs/Header header
RobotPlan[] plans
