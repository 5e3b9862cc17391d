"""Exceptions of the simulated world (no rclpy)."""

from __future__ import annotations

from picker_core.robot_config import RobotConfigError


class WorldError(RuntimeError):
    """Base class of the world's errors."""


class WorldConfigError(WorldError, RobotConfigError):
    """A robot or scenario configuration is missing, malformed, or names an unknown key or scenario.

    `key` is the dotted path of the offending key (e.g. "greenhouse_tomato.params.aisle_lenght") or the
    scenario name; the message always contains it.
    """

    def __init__(self, key: str, message: str) -> None:
        RobotConfigError.__init__(self, key, message)  # RuntimeError precedes it in the MRO


class WorldCommandError(WorldError, ValueError):
    """An actuator command was rejected (NaN/inf, wrong size, unknown camera or frame); actuators hold."""
