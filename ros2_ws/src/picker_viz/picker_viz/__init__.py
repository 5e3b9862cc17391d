"""What a viewer (RViz, Foxglove) shows of the running graph or a bag: `robot_description_node` (the URDF
from config/robot.yaml), `markers` + `markers_node` (MarkerArrays of fruit truth, detections, planner
tracks by status, stop points, the pick box and the path) and `foxglove_bridge_node` (an optional live view
over Foxglove's WebSocket protocol)."""
