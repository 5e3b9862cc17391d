"""Data passed between the hand-camera features, the servo laws and the joint mapping (pure, no rclpy).

Units: pixels for image quantities, metres and radians (SI) for the robot; the paper reproduction
(picker_core.servo.paper_sim) feeds the same laws in millimetres, the laws themselves are unit-agnostic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class ServoError(RuntimeError):
    """A servo law or loop was configured or fed inconsistently; the message names the quantity."""


@dataclass(frozen=True)
class ImageFeatures:
    """Target blob in the hand camera, measured from pixels.

    u, v: blob centre (px); area: visible blob area (px^2); visible_fraction: visible area / area of the
    fitted full disc (1 when the whole fruit is in the image); touches_border: the blob reaches the border.
    """

    u: float
    v: float
    area: float
    visible_fraction: float = 1.0
    touches_border: bool = False
    stamp_s: float = math.nan

    @property
    def finite(self) -> bool:
        return all(math.isfinite(x) for x in (self.u, self.v, self.area, self.visible_fraction))

    @property
    def uv(self) -> FloatArray:
        return np.array([self.u, self.v])


@dataclass(frozen=True)
class ServoObservation:
    """What a law may use at one control step (nothing from simulator truth).

    features: hand-camera blob (None: target not seen this step).
    estimate_cam: the global estimate of the fruit centre in the current camera optical frame (eq. 12),
        from the goal's base_link position and forward kinematics (m); None when unknown.
    q: joint vector (lift, waist, shoulder, elbow, wrist) for the joint-space law.
    """

    features: ImageFeatures | None
    estimate_cam: FloatArray | None
    q: FloatArray | None = None


@dataclass(frozen=True)
class ServoCommand:
    """One control step of a law: a camera body twist [v; w] (camera optical frame) or joint velocities.

    Exactly one of camera_twist / joint_velocity is set. e_omega: rotation error u*theta (rad);
    e_v: [e_u, e_v] (px) and the depth error (m); time_bound: remaining-time bound (s, NaN if none).
    """

    camera_twist: FloatArray | None
    joint_velocity: FloatArray | None
    e_omega: FloatArray = field(default_factory=lambda: np.zeros(3))
    e_v: FloatArray = field(default_factory=lambda: np.full(3, math.nan))
    pixel_error: float = math.nan
    depth_estimate: float = math.nan
    time_bound: float = math.nan

    def __post_init__(self) -> None:
        if (self.camera_twist is None) == (self.joint_velocity is None):
            raise ServoError("a ServoCommand holds exactly one of camera_twist and joint_velocity")
