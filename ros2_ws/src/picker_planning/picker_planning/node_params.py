"""chassis_planner's own parameters (the planner's are on the core dataclasses it declares beside them)."""

from __future__ import annotations

from dataclasses import dataclass, field

from picker_common.params import param


@dataclass(frozen=True)
class NodeParams:
    """The node's own parameters; the planner's are HarvestParams, FusionConfig, DriveLimits, CruiseParams."""

    control_rate_hz: float = field(default=20.0, metadata=param("control step rate (Hz)", range=(1.0, 200.0)))
    status_rate_hz: float = field(default=2.0, metadata=param("planner/status rate (Hz)", range=(0.1, 50.0),
                                                              dynamic=True))
    map_frame: str = field(default="map", metadata=param("frame of the path and stop point"))
    base_frame: str = field(default="base_link", metadata=param("robot frame of fruit arrays and goals"))
    autostart: bool = field(default=False, metadata=param("start harvesting without planner/start"))
    robot_config_dir: str = field(default="", metadata=param(
        "directory of robot.yaml (empty: the installed config, picker_core.resources)"))
    state_file: str = field(default="", metadata=param(
        "save the harvest here and resume from it at start-up (empty: no state kept)"))
