"""Robot geometry: lives in picker_core.robot_config (shared with the nodes); re-exported for the world."""

from picker_core.robot_config import *  # noqa: F403
from picker_core.robot_config import (  # noqa: F401 - explicit names for type checkers
    FINGER_JOINT_NAMES,
    JOINT_NAMES,
    RobotConfig,
    RobotConfigError,
    default_config_dir,
    load_robot_config,
)
