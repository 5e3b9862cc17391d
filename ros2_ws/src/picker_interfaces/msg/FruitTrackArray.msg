# Every track of the chassis planner's fruit map (planner/tracks, latched, published when it changes).
# header.frame_id is the planner's map frame; header.stamp the time of the snapshot.
std_msgs/Header header
# Increases by one at every change of the map.
uint32 revision
FruitTrack[] tracks
