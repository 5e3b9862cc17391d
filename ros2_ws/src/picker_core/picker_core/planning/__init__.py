"""Chassis planning and harvest management (Shi et al. 2020 §2), pure: no rclpy.

Modules:
- `cruise`: aisles as polylines, the serpentine cruise path with transfer legs, `Pose2D`.
- `stop_rule`: Shi's stop-point rule in the arm base frame (eq. 7), pick orders, lift height per fruit.
- `fruit_map`: fruit tracks across surveys and sources (association, fusion, attempts).
- `chassis`: acceleration-limited drive to a stop on a polyline (rotate in place, follow, brake).
- `harvest`: the mission state machine used by the chassis_planner node.
"""

from picker_core.planning.errors import PlanningConfigError, PlanningError

__all__ = ["PlanningConfigError", "PlanningError"]
