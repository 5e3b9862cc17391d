uint8 OPEN=0
uint8 ARMED=1
uint8 CLOSING=2
uint8 HOLDING=3
uint8 RELEASING=4
uint8 FAULT=5

std_msgs/Header header
uint8 state
bool beam_blocked
# Id of the fruit the arm says it is picking ("" when unknown).
string fruit_id
# Human-readable reason of the last transition (e.g. FAULT cause).
string detail
# Mean finger closure 0 (open) .. 1 (closed).
float32 finger_closure
