# One fruit track of the chassis planner's map (picker_core.planning.fruit_map): the fused estimate of one
# fruit from every view that joined it, and what the planner does with it.

uint8 UNRIPE=0
uint8 TURNING=1
uint8 RIPE=2

string STATUS_PENDING=pending
string STATUS_PICKED=picked
string STATUS_FAILED=failed
string STATUS_SKIPPED=skipped
string STATUS_MERGED=merged

string id
# Fused position in the frame of the enclosing FruitTrackArray header (m).
geometry_msgs/Point position
# Stage by confidence-weighted vote of the views (UNRIPE, TURNING, RIPE).
uint8 stage
# Fused diameter (m); NaN when no view gave one.
float32 diameter
# Number of views fused into the track.
uint32 n_obs
# Cameras that saw it (stereo, fixed).
string[] sources
# Nearest view so far, ahead of the arm base along the aisle (m); NaN before the first view.
float32 min_ahead_m
# One of the STATUS_* strings.
string status
# Pick attempts made.
uint32 attempts
# For STATUS_MERGED: the id of the track it joined ("" otherwise).
string merged_into
# True when nothing blocks sending it to the arm.
bool pickable
# Why it is not sent ("" when pickable): status and last reason, stage vote, or views missing.
string why_not
# Result codes of its attempts and skips, oldest first.
string[] reasons
