# A task moved from one robot to another (after a breakdown).
int32 task
int32 from_robot
int32 to_robot
