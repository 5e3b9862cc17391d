std_msgs/Header header
# e.g. fruit_grasped, fruit_detached, fruit_in_bin, fruit_dropped, watchdog, command_rejected
string kind
string fruit_id
string detail
