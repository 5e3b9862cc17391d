# One fruit, as estimated by a perception source or as known by the simulator (source "truth").
# position is in the frame of the enclosing FruitArray header (metres).

uint8 UNRIPE=0
uint8 TURNING=1
uint8 RIPE=2

# Truth-only life-cycle state (perception sources leave STATE_UNKNOWN).
uint8 STATE_UNKNOWN=0
uint8 ATTACHED=1
uint8 GRASPED=2
uint8 DETACHED=3
uint8 IN_BIN=4
uint8 DROPPED=5

string id
geometry_msgs/Point position
# Estimated diameter (m).
float32 diameter
# Ripeness score 0 (green) .. 1 (fully ripe).
float32 ripeness
uint8 stage
# 0..1; for image sources the visible-area ratio times the match quality.
float32 confidence
# stereo | fixed | hand | truth
string source
uint8 state
