# What the fleet_coordinator did or saw (picker_core.planning.fleet.FleetEvent).
std_msgs/Header header           # stamp: the coordinator's clock
string kind                      # handout, done, dead, stuck, revoked, returned, refused, finished
string robot
string lease
int32 aisle                      # -1: none
string detail                    # JSON object: the kind's figures (segment, overlap, silence, ...)
