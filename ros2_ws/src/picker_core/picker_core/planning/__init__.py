"""Chassis planning and harvest management (Shi et al. 2020 §2), pure: no rclpy.

Modules:
- `cruise`: aisles as polylines, the serpentine cruise path with transfer legs, `Pose2D`.
- `stop_rule`: Shi's stop-point rule in the arm base frame (eq. 7), pick orders, lift height per fruit.
- `fruit_map`: fruit tracks across surveys and sources (association, fusion, attempts).
- `chassis`: acceleration-limited drive to a stop on a polyline (rotate in place, follow, brake).
- `harvest`: the mission's phase machine used by the chassis_planner node, over its parts:
  `survey` (views, and which survey each fruit array belongs to), `stops` (the decision at rest,
  repositions), `picks` (the pick queue), `arm_gate` (when the lift and chassis may move),
  `pose_history` (odom by stamp), `status` (counters, the planner/status document).
- `config`: the harvest's parameters (`HarvestParams`, one definition each) and `HarvestConfig`.
"""

from picker_core.planning.errors import PlanningConfigError, PlanningError

__all__ = ["PlanningConfigError", "PlanningError"]
