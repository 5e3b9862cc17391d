# One hand-out of the fleet_coordinator: a stretch of an aisle's planted range to one robot.
string lease
string robot
int32 aisle
float64 x_from                   # planted range handed out, map x (m)
float64 x_to
int8 direction                   # +1 driven along +x, -1 along -x
bool handover                    # the remainder of another robot's lease
string state                     # active | done | revoked
