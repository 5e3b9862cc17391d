# The chassis planner's state and counters (planner/status, at status_rate_hz and on each phase change).
# Times are seconds of the node's clock (sim time when a simulator runs); distances in metres.
std_msgs/Header header

# Harvest phase: idle | drive | survey | pick | done | stopped (picker_core.planning.harvest.Phase).
string phase
# The latest decision or event, for people.
string message
# Current leg of the cruise path and its aisle ("" and -1 before the start or after the end).
string leg
int32 aisle
# Arc length along the current leg and the target stop's (m); NaN when unknown.
float64 s
float64 target_s
# True while odometry arrives.
bool odom_ok
# Fruit the arm is working on ("" when none) and the queue of the current stop.
string current_fruit
string[] queue
# The arm's last reported phase (arm/servo_state; "" before the first).
string arm_phase
# Counters since the start.
uint32 stops
uint32 surveys
uint32 moving_surveys
uint32 repositions
uint32 late_arrays
uint32 arm_wait_timeouts
uint32 attempts
# Fruit map counts: live tracks, of which ripe and not ripe by vote; tracks by status.
uint32 tracks
uint32 ripe_seen
uint32 unripe_seen
uint32 picked
uint32 failed
uint32 skipped
# Tracks that could be sent to the arm now.
uint32 pending_ripe
# Failed tracks by their last result code (parallel arrays).
string[] failed_reasons
uint32[] failed_counts
# Time spent in each phase so far (parallel arrays; s) and the share of it spent driving (0..1).
string[] phase_names
float64[] phase_time_s
float64 driving_share
