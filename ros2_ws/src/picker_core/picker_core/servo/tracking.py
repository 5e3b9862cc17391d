"""Which blob the hand camera follows during one pick (pure, no rclpy).

An image with no tracked blob looks for the target near the projection of the global estimate, with the
size gate of the estimate's range and the diameter prior (servo.features), and a wider position gate when
the estimate is the fixed camera's only. Later images look near the blob tracked in the previous one;
when it is lost, the next image starts again from the estimate. Outside the servo phases nothing is
tracked (`forget`): tracking through the pre-position sweep latches onto fruit far behind the target
(other rows), which the servo would then chase. The caller segments outside its lock: `request` says what
to look for, `update` takes what was found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from numpy.typing import ArrayLike

from picker_core.camera import PinholeCamera
from picker_core.params import param
from picker_core.servo.features import HandFeatureParams, HandObservation, expected_radius_px
from picker_core.servo.loop import ServoLoop
from picker_core.servo.types import ImageFeatures


@dataclass(frozen=True)
class TrackParams:
    """How the target is acquired; the arm_servo node declares this as its parameter."""

    acquire_gate_fixed_px: float = field(
        default=220.0,
        metadata=param(
            "hand-camera gate (px) while acquiring a target whose global estimate is the fixed camera's only "
            "(its size-prior depth is off by up to 8 cm in a canopy; stereo targets keep the 130 px gate)",
            range=(20.0, 400.0), dynamic=True,
        ),
    )

    def acquire_params(self, features: HandFeatureParams, fixed_only: bool) -> HandFeatureParams:
        """The feature parameters of an image with no tracked blob (test_servo_target_choice.py)."""
        return replace(features, gate_px=self.acquire_gate_fixed_px) if fixed_only else features


@dataclass(frozen=True)
class FeatureRequest:
    """What to look for in one hand-camera image."""

    params: HandFeatureParams
    anchor: tuple[float, float] | None  # where the target should be (px); None: the largest blob
    radius_px: float  # its expected apparent radius (px), NaN when unknown


class HandTracker:
    """The tracked blob of one pick and the latest hand-camera features. Not thread-safe."""

    def __init__(self, features: HandFeatureParams, acquire: HandFeatureParams, diameter_m: float) -> None:
        self.features_params = features
        self.acquire_params = acquire
        self.diameter_m = diameter_m if diameter_m > 0 else math.nan
        self.anchor: tuple[float, float] | None = None
        self.radius_px = math.nan  # the tracked blob's radius, NaN when not tracking
        self.features: ImageFeatures | None = None
        self.fills_view = False
        self.last_image_t: float | None = None

    def forget(self) -> None:
        """Acquire afresh from the next image on (outside the servo phases)."""
        self.anchor, self.radius_px, self.features = None, math.nan, None

    def request(self, loop: ServoLoop, q: ArrayLike | None, camera: PinholeCamera) -> FeatureRequest:
        """Look near the tracked blob, else (with joint positions) near the estimate's projection."""
        if self.anchor is None and q is not None:
            radius = expected_radius_px(camera, loop.estimate_cam(q), self.diameter_m)
            return FeatureRequest(self.acquire_params, loop.predicted_uv(q), radius)
        return FeatureRequest(self.features_params, self.anchor, self.radius_px)

    def update(self, obs: HandObservation) -> None:
        """Track the blob found; when none was, the next image starts again from the estimate."""
        self.features = obs.features
        self.fills_view = obs.fills_view
        self.anchor = (obs.features.u, obs.features.v) if obs.features is not None else None
        self.radius_px = obs.radius_px if obs.features is not None else math.nan
