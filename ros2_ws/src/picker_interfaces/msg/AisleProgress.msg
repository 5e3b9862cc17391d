# A fleet robot's progress on its lease, the coordinator's sign of life (chassis_planner, at its status rate).
std_msgs/Header header           # stamp: the robot's own clock
string robot
string lease                     # '' while it holds none
int32 aisle                      # -1 while it holds none
string phase                     # its planner phase (drive, survey, pick, wait, stopped, done, ...)
float64 work_s                   # m along the lease's aisle line; NaN while on the approach
int32 picked                     # the robot's totals
int32 attempts
float64 x                        # map pose (m)
float64 y
