"""Point and area interaction matrices of the hand camera, checked by finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.camera import CameraModelError, PinholeCamera
from picker_core.image_jacobian import (
    normalized_point_interaction,
    point_interaction,
    sphere_area_interaction,
    sphere_area_normalized,
    sphere_image_area,
    translational_split,
)

CAM = PinholeCamera.from_fov(320, 240, math.radians(70.0))  # the hand camera of config/robot.yaml
H = 1e-6


def moved(p_cam: np.ndarray, twist: np.ndarray, h: float) -> np.ndarray:
    """The fixed point seen from a camera that moved for h s with body twist [v; w] (to first order)."""
    v, w = twist[:3], twist[3:]
    return p_cam + h * (-v - np.cross(w, p_cam))


def fd_rows(f, p_cam: np.ndarray) -> np.ndarray:
    cols = [
        (np.atleast_1d(f(moved(p_cam, e, H))) - np.atleast_1d(f(moved(p_cam, e, -H)))) / (2 * H)
        for e in np.eye(6)
    ]
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("p", [(0.03, -0.02, 0.3), (-0.05, 0.04, 0.12), (0.0, 0.0, 0.5)])
def test_point_interaction_matches_finite_differences_of_the_projection(
    p: tuple[float, float, float],
) -> None:
    pc = np.array(p)
    uv = CAM.project(pc)[0]
    jac = point_interaction(CAM, uv, pc[2])
    fd = fd_rows(lambda q: CAM.project(q)[0], pc)
    np.testing.assert_allclose(jac, fd, atol=1e-5 * np.abs(jac).max())


def test_signs_moving_right_shifts_the_image_left_and_forward_spreads_points() -> None:
    uv = np.array([CAM.cx + 40.0, CAM.cy - 25.0])
    jac = point_interaction(CAM, uv, 0.2)
    assert jac[0, 0] < 0 and jac[1, 1] < 0  # +x / +y camera motion moves the image towards -u / -v
    du_forward = jac[:, 2]
    assert du_forward[0] > 0 and du_forward[1] < 0  # away from the principal point
    # A rotation about +y (pan right) moves every point left (du < 0 at the centre).
    assert point_interaction(CAM, [CAM.cx, CAM.cy], 0.2)[0, 4] == pytest.approx(-CAM.fx)


def test_translational_split_is_mehtas_j1_and_j2() -> None:
    uv = np.array([200.0, 70.0])
    z = 0.25
    j1, j2 = translational_split(CAM, uv)
    jac = point_interaction(CAM, uv, z)
    vt = np.array([0.01, -0.02, 0.03])
    np.testing.assert_allclose(jac[:, :3] @ vt, (-j1 @ vt[:2] + j2 * vt[2]) / z, atol=1e-9)


def test_normalized_interaction_rejects_bad_depth() -> None:
    with pytest.raises(CameraModelError, match="depth"):
        normalized_point_interaction(0.1, 0.1, 0.0)
    with pytest.raises(CameraModelError, match="depth"):
        normalized_point_interaction(0.1, 0.1, math.nan)


def test_exact_sphere_area_on_axis_and_its_small_sphere_model() -> None:
    z, r = 0.3, 0.035
    exact = sphere_image_area(CAM, [0.0, 0.0, z], r)
    assert exact == pytest.approx(math.pi * r * r / (z * z - r * r) * CAM.fx * CAM.fy, rel=1e-12)
    # Off axis the ellipse is larger (1/cos^3 law) and the small-sphere model follows it.
    p = np.array([0.12, -0.05, 0.3])
    model = sphere_area_normalized(p, 0.005) * CAM.fx * CAM.fy
    assert sphere_image_area(CAM, p, 0.005) == pytest.approx(model, rel=1e-3)
    on_axis = np.array([0.0, 0.0, np.linalg.norm(p)])
    assert sphere_image_area(CAM, p, 0.005) > sphere_image_area(CAM, on_axis, 0.005)
    with pytest.raises(CameraModelError, match="inside"):
        sphere_image_area(CAM, [0.0, 0.0, 0.01], 0.02)


@pytest.mark.parametrize("p", [(0.03, -0.02, 0.3), (-0.08, 0.05, 0.25), (0.0, 0.0, 0.4)])
def test_area_interaction_matches_finite_differences_of_the_exact_area(p: tuple[float, float, float]) -> None:
    pc, r = np.array(p), 0.004
    area = sphere_image_area(CAM, pc, r)
    row = sphere_area_interaction(pc[0] / pc[2], pc[1] / pc[2], pc[2], area)
    fd = fd_rows(lambda q: sphere_image_area(CAM, q, r), pc)[0]
    # The model is the small-sphere limit: error O((R/D)^2) of the largest entry.
    np.testing.assert_allclose(row, fd, atol=5e-3 * np.abs(fd).max())
    if p[0] == 0.0:
        assert row[2] == pytest.approx(2 * area / pc[2])  # approaching grows the area
