# Every lease the fleet_coordinator has handed out (latched; published on every change).
std_msgs/Header header           # stamp: the coordinator's clock
AisleLease[] leases
