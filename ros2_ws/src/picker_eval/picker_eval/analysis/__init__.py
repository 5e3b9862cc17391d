"""Offline analysis of a recorded run (no ROS graph): per-fruit timelines, outcomes, cycle times, servo
error curves, ranging error against ground truth, ripeness confusion, chassis path.

Reads a rosbag2 bag with rosbags (messages decoded from the bag's own schemas). Topics (all optional; what
is absent is reported as absent): `sim/fruits` (truth, `map` frame), `global/stereo/fruits`,
`global/fixed/fruits` (estimates, usually `base_link`), `sim/events`, `arm/servo_state`, `gripper/state`,
`odom`, `/tf`, `/tf_static`, `planner/status` (std_msgs/String, one JSON object), `planner/path`,
`planner/stop_point`, `arm/pick/_action/feedback` and `status`, `/clock`.

`read` decodes a bag into a `RunData` (`run_data`), `frames` puts estimates into the truth frame, `metrics`
computes every figure. Ground truth is used here for evaluation only.
"""

from .metrics import analyse, confusion, cycle_times, fruit_timelines, harvest_summary, ranging, servo_curves
from .read import read_run
from .run_data import STAGE_NAMES, TOPICS, BagAnalysisError, Estimate, FruitTruth, RunData

__all__ = [
    "STAGE_NAMES", "TOPICS", "BagAnalysisError", "Estimate", "FruitTruth", "RunData", "analyse", "confusion",
    "cycle_times", "fruit_timelines", "harvest_summary", "ranging", "read_run", "servo_curves",
]
