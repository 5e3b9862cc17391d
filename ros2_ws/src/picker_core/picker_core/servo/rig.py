"""A kinematic test rig for the servo loop (pure, no PyBullet): exact joint integration, a rendered sphere.

The arm follows the commanded joint velocities exactly; the hand camera image is a red sphere (the fruit)
on a green background, rasterised exactly from the pinhole model; the photoelectric beam is a ray along
the approach axis of `beam_range` m. Used by the unit tests to check the pixels -> features -> law ->
joints loop end to end; the benchmark runs the same loop against the PyBullet world instead.
Ground truth here is the rig's own state: it renders pixels and scores, it never reaches the laws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_core.camera import PinholeCamera
from picker_core.kinematics import ArmGeometry, as_joint_vector, base_T_camera, forward
from picker_core.transforms import invert

FloatArray = NDArray[np.float64]
FRUIT_RGB = (200, 20, 25)  # hue ~178 (OpenCV): ripe
LEAF_RGB = (40, 90, 30)


def render_sphere(
    camera: PinholeCamera,
    centre_cam: ArrayLike,
    radius: float,
    rng: np.random.Generator | None = None,
    noise: float = 0.0,
) -> NDArray[np.uint8]:
    """RGB image of one sphere (pixel centre inside the silhouette cone -> fruit colour)."""
    c = np.asarray(centre_cam, dtype=float).reshape(3)
    img = np.empty((camera.height, camera.width, 3), dtype=np.uint8)
    img[:] = LEAF_RGB
    rho = float(np.linalg.norm(c))
    if rho > radius:
        uu, vv = np.meshgrid(np.arange(camera.width, dtype=float), np.arange(camera.height, dtype=float))
        x = (uu - camera.cx) / camera.fx
        y = (vv - camera.cy) / camera.fy
        dot = (x * c[0] + y * c[1] + c[2]) / (rho * np.sqrt(x * x + y * y + 1.0))
        img[dot > math.sqrt(1.0 - (radius / rho) ** 2)] = FRUIT_RGB
    else:
        img[:] = FRUIT_RGB
    if rng is not None and noise > 0:
        img = np.clip(img.astype(float) + rng.normal(0.0, noise, img.shape), 0, 255).astype(np.uint8)
    return img


@dataclass(frozen=True)
class RigContact:
    centring_error_m: float  # distance of the fruit centre from the approach axis
    stop_error_m: float  # palm-to-fruit-surface distance minus the trigger distance
    knocked: bool  # the palm entered the fruit


class KinematicRig:
    def __init__(
        self,
        geom: ArmGeometry,
        camera: PinholeCamera,
        fruit_base: ArrayLike,
        radius: float,
        q0: ArrayLike,
        beam_range: float = 0.01,
    ) -> None:
        self.geom, self.camera = geom, camera
        self.fruit = np.asarray(fruit_base, dtype=float).reshape(3)
        self.radius = radius
        self.q = as_joint_vector(q0).copy()
        self.beam_range = beam_range
        self.knocked = False

    def image(self, rng: np.random.Generator | None = None, noise: float = 0.0) -> NDArray[np.uint8]:
        cam_T_base = invert(base_T_camera(self.geom, self.q))
        c = cam_T_base[:3, :3] @ self.fruit + cam_T_base[:3, 3]
        return render_sphere(self.camera, c, self.radius, rng, noise)

    def _palm_fruit(self) -> tuple[float, float]:
        """(distance along the approach axis, distance from the axis) of the fruit centre from the palm."""
        t = forward(self.geom, self.q)
        d = self.fruit - t[:3, 3]
        along = float(d @ t[:3, 2])
        return along, float(np.linalg.norm(d - along * t[:3, 2]))

    def beam_blocked(self) -> bool:
        along, off = self._palm_fruit()
        if off >= self.radius or along <= 0:
            return False
        surface = along - math.sqrt(self.radius**2 - off**2)
        return surface <= self.beam_range

    def step(self, qdot: ArrayLike, dt: float) -> None:
        self.q = np.clip(
            self.q + np.asarray(qdot, dtype=float) * dt, self.geom.lower_array, self.geom.upper_array
        )
        along, off = self._palm_fruit()
        if math.hypot(along, off) < self.radius:
            self.knocked = True

    def contact(self) -> RigContact:
        along, off = self._palm_fruit()
        surface = along - math.sqrt(max(self.radius**2 - off**2, 0.0))
        return RigContact(centring_error_m=off, stop_error_m=surface - self.beam_range, knocked=self.knocked)
