"""The arm's parameters, one definition each, and the configuration of one pick built from them (no rclpy).

A parameter is a field of the core config it tunes, with its ROS metadata (picker_core.params.param):
the tunable part of each config is its base class (LoopTimeouts of LoopParams, PickTuning of PickParams,
SequencerTuning of SequencerParams), plus LawParams (the law), TrackParams (target acquisition) and the
node's own wiring (ArmNodeParams).
`ArmConfig` groups them; the arm_servo node declares every group under the field names themselves (no
prefix: they are unique across the groups, test_servo_config.py) and hands the ArmConfig on. The fixed
design values of each config stay plain fields of the subclass. The fields declared `dynamic` (the gains,
the control rate, the time limits, speeds and the acquisition gate) may change at run time: the node swaps
the group in (`with_group`) and the next pick is built from it (a pick under way keeps its own).
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from picker_core.camera import PinholeCamera
from picker_core.kinematics import ArmGeometry, KinematicsError
from picker_core.params import ParameterError, param
from picker_core.robot_config import RobotConfigError, load_robot_config
from picker_core.servo.features import HandFeatureParams
from picker_core.servo.laws import LawParams
from picker_core.servo.loop import LoopParams, LoopTimeouts
from picker_core.servo.pick import PickParams, PickTuning
from picker_core.servo.pick_fsm import SequencerParams, SequencerTuning
from picker_core.servo.tracking import TrackParams

T = TypeVar("T")


def extend(cls: type[T], tuning: Any, **more: Any) -> T:
    """An instance of the config `cls` with every field of the dataclass instance `tuning` (one of its base
    classes) and `more`; the other fields keep their defaults."""
    values = {f.name: getattr(tuning, f.name) for f in dataclasses.fields(tuning)}
    return cls(**values, **more)


@dataclass(frozen=True)
class ArmNodeParams:
    """The arm_servo node's own wiring."""

    robot_config: str = field(default="", metadata=param(
        "robot.yaml or its directory ('' = the installed config, picker_core.resources)"))
    hand_camera_enable_service: str = field(default="hand_camera/enable", metadata=param(
        "SetBool service that starts/stops the hand camera for a pick (optional: a camera without it "
        "streams all the time; '' = never call)"))
    base_frame: str = field(default="base_link", metadata=param("frame of the arm kinematics"))


@dataclass(frozen=True)
class ArmConfig:
    """Every parameter of the arm, grouped by the config it tunes."""

    law: LawParams = field(default_factory=LawParams)
    sequencer: SequencerTuning = field(default_factory=SequencerTuning)
    pick: PickTuning = field(default_factory=PickTuning)
    loop: LoopTimeouts = field(default_factory=LoopTimeouts)
    track: TrackParams = field(default_factory=TrackParams)
    node: ArmNodeParams = field(default_factory=ArmNodeParams)

    @classmethod
    def groups(cls) -> tuple[type, ...]:
        """The group classes, in declaration order."""
        hints = typing.get_type_hints(cls)
        return tuple(hints[f.name] for f in dataclasses.fields(cls))

    @classmethod
    def declared(cls, declare: Callable[[type[Any]], Any]) -> ArmConfig:
        """The groups as `declare(group_class)` returns them (a node: picker_common.params.declare_params)."""
        return cls(*(declare(group) for group in cls.groups()))

    def with_group(self, group: Any) -> ArmConfig:
        """A copy with the group of `group`'s class replaced by it (a run-time parameter change)."""
        for f, cls in zip(dataclasses.fields(self), self.groups()):
            if type(group) is cls:
                changes: dict[str, Any] = {f.name: group}
                return dataclasses.replace(self, **changes)
        raise TypeError(f"{type(group).__name__} is not a group of ArmConfig")

    def sequencer_params(self, stereo: bool) -> SequencerParams:
        """The sequencer config of one target; `stereo`: its global estimate has a stereo source."""
        pick = extend(PickParams, self.pick).for_estimate(stereo)
        return extend(SequencerParams, self.sequencer, pick=pick, loop=extend(LoopParams, self.loop))

    def feature_params(self) -> HandFeatureParams:
        """The hand-camera feature parameters while a blob is tracked."""
        return HandFeatureParams()


@dataclass(frozen=True)
class ArmRobot:
    """What the arm's nodes take from robot.yaml."""

    geom: ArmGeometry
    hand_camera: PinholeCamera  # the nominal model, used until the first camera_info arrives


def load_arm_robot(path: str) -> ArmRobot:
    """robot.yaml through the one loader: '' = the installed config (picker_core.resources), else the file
    robot.yaml or its directory; ParameterError naming `robot_config` when it cannot be used."""
    try:
        if not path:
            robot = load_robot_config()
        else:
            p = Path(path)
            if p.name == "robot.yaml":
                p = p.parent
            elif not p.is_dir():
                raise RobotConfigError(path, "expected robot.yaml or its directory")
            robot = load_robot_config(p)
        geom = ArmGeometry.from_config(robot)
    except (RobotConfigError, KinematicsError) as exc:
        raise ParameterError(f"parameter 'robot_config': {exc}") from exc
    hc = robot.hand_camera
    return ArmRobot(geom, PinholeCamera.from_fov(int(hc.width), int(hc.height), math.radians(float(hc.hfov_deg))))
