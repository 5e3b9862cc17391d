"""The sim_bridge node's parameters: one frozen dataclass whose fields carry their ROS descriptors.

The node declares it (picker_common.params.declare_params); config/sim_bridge.yaml sets the same names.
Rates are Hz of sim time unless noted; times are seconds of sim time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import yaml
from picker_core.params import ParameterError, param


@dataclass(frozen=True)
class SimBridgeParams:
    scenario: str = field(
        default="greenhouse_tomato", metadata=param("scenario name (config/scenarios/NAME.yaml)")
    )
    seed: int = field(default=0, metadata=param("scenario seed", range=(0, 2**31 - 1)))
    scenario_overrides: str = field(
        default="",
        metadata=param(
            "YAML mapping (as a string) merged into the scenario file, e.g. "
            "-p scenario_overrides:=\"'{params: {aisles: 2}}'\""
        ),
    )
    realism: str = field(
        default="",
        metadata=param(
            "realism profile (config/realism/NAME.yaml: ideal, lab, field; '' = the scenario file's, ideal "
            "without one); dials one by one through scenario_overrides' realism mapping"
        ),
    )
    config_dir: str = field(
        default="",
        metadata=param("directory with robot.yaml and scenarios/ ('' = picker_core.resources.config_dir())"),
    )
    renderer: str = field(default="auto", metadata=param("renderer", choices=("auto", "egl", "tiny")))
    physics_rate_hz: float = field(
        default=240.0, metadata=param("fixed physics rate (Hz)", range=(60.0, 2000.0))
    )
    rtf: float = field(
        default=1.0, metadata=param("real-time factor to pace to; 0 free-runs", range=(0.0, 20.0))
    )
    clock_rate_hz: float = field(
        default=100.0, metadata=param("/clock rate (Hz of sim time)", range=(100.0, 1000.0))
    )
    joint_state_rate_hz: float = field(
        default=100.0, metadata=param("joint_states rate (Hz)", range=(1.0, 500.0))
    )
    tf_rate_hz: float = field(default=50.0, metadata=param("/tf and odom rate (Hz)", range=(1.0, 500.0)))
    photoelectric_rate_hz: float = field(
        default=100.0, metadata=param("photoelectric rate (Hz)", range=(1.0, 500.0))
    )
    fruits_rate_hz: float = field(
        default=2.0, metadata=param("sim/fruits truth rate (Hz)", range=(0.0, 50.0))
    )
    diagnostics_rate_hz: float = field(
        default=1.0, metadata=param("diagnostics rate (Hz, wall)", range=(0.1, 10.0))
    )
    stereo_rate_hz: float = field(
        default=1.0, metadata=param("stereo pair rate (Hz, sim)", range=(0.0, 30.0))
    )
    fixed_camera_rate_hz: float = field(
        default=2.0, metadata=param("fixed camera rate (Hz, sim)", range=(0.0, 30.0))
    )
    hand_camera_rate_hz: float = field(
        default=10.0, metadata=param("hand camera rate (Hz, sim)", range=(0.0, 60.0))
    )
    cmd_vel_timeout_s: float = field(
        default=0.5, metadata=param("chassis watchdog (s, sim)", range=(0.05, 10.0))
    )
    arm_command_timeout_s: float = field(
        default=0.2, metadata=param("arm velocity watchdog (s, sim)", range=(0.02, 10.0))
    )
    global_cameras_on_demand: bool = field(
        default=False,
        metadata=param(
            "stereo and fixed camera render only on a capture request (stereo/capture, fixed_camera/capture: "
            "Trigger; one frame at the next tick), not at their periodic rates; false: periodic, and a request "
            "adds a frame at once"
        ),
    )
    hand_camera_on_demand: bool = field(
        default=True,
        metadata=param(
            "render the hand camera only while enabled through hand_camera/enable (SetBool; arm_servo "
            "enables it for a pick) and subscribed; false: whenever subscribed"
        ),
    )
    passive_subscribers: tuple[str, ...] = field(
        default=("recorder",),
        metadata=param(
            "node names whose image subscriptions alone do not make a camera render (a recording keeps "
            "the frames the graph asked for; empty = every subscriber counts)"
        ),
    )
    publish_map_odom: bool = field(default=True, metadata=param("publish map -> odom (identity) on /tf"))
    start_paused: bool = field(default=False, metadata=param("start with the physics paused"))


def parse_overrides(text: str) -> dict[str, Any] | None:
    """The scenario_overrides parameter as a mapping (None when blank); ParameterError naming it otherwise."""
    try:
        overrides = yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError as exc:
        raise ParameterError(f"parameter 'scenario_overrides': invalid YAML: {exc}") from exc
    if overrides is not None and not isinstance(overrides, dict):
        raise ParameterError("parameter 'scenario_overrides': must be a YAML mapping")
    return overrides
