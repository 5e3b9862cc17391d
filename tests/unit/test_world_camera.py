"""Rendered pixels follow camera_info exactly (K, P with -fx*B), ROS optical convention, disparity"""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.transforms import apply, invert
from picker_world.world import CAMERAS, TOOL_R_HAND_OPTICAL, World

SPHERE_D = 0.07


@pytest.fixture(scope="module", params=["tiny", "auto"])
def world(request):
    w = World("depth_sweep", seed=0, renderer=request.param)
    yield w
    w.close()


def red_blob_centre(rgb: np.ndarray) -> tuple[float, float, int]:
    """Centroid (u, v) of the red fruit's pixels (any shading: red clearly above green)."""
    img = rgb.astype(int)
    mask = (img[:, :, 0] > img[:, :, 1] + 25) & (img[:, :, 0] > 30)
    vs, us = np.nonzero(mask)
    return float(us.mean()), float(vs.mean()), int(mask.sum())


def silhouette_centre(fx: float, fy: float, cx: float, cy: float, c: np.ndarray, radius: float) -> np.ndarray:
    """Centre of a sphere's image ellipse (not the projection of its centre when off-axis)."""
    alpha = math.asin(radius / float(np.linalg.norm(c)))
    xn, yn = c[0] / c[2], c[1] / c[2]
    rho = math.hypot(xn, yn)
    if rho < 1e-12:
        return np.array([cx, cy])
    th = math.atan(rho)
    rc = 0.5 * (math.tan(th - alpha) + math.tan(th + alpha))
    return np.array([fx * xn / rho * rc + cx, fy * yn / rho * rc + cy])


def test_camera_info_models(world: World) -> None:
    cfg = world.robot_config
    left, right = world.camera("stereo_left"), world.camera("stereo_right")
    assert (left.width, left.height, left.fx, left.fy) == (
        cfg.stereo.width,
        cfg.stereo.height,
        cfg.stereo.fx,
        cfg.stereo.fy,
    )
    assert left.tx == 0.0
    assert right.P[0, 3] == pytest.approx(-cfg.stereo.fx * cfg.stereo.baseline)
    fixed = world.camera("fixed_camera")
    assert (fixed.fx, fixed.fy, fixed.width, fixed.height) == (833.57, 767.02, 640, 480)
    hand = world.camera("hand_camera")
    assert math.degrees(hand.hfov_rad) == pytest.approx(cfg.hand_camera.hfov_deg)


def test_stereo_mounts_follow_shi_eq4(world: World) -> None:
    """Pair centre 0.20 m ahead of the arm base, axes aligned; right camera +B along the left optical x."""
    ab = world.link_transform("arm_base_link")
    wl, wr = (
        world.link_transform("stereo_left_optical_frame"),
        world.link_transform("stereo_right_optical_frame"),
    )
    mid = apply(invert(ab), 0.5 * (wl[:3, 3] + wr[:3, 3]))
    assert mid == pytest.approx([0.20, 0.0, 0.0], abs=1e-9)
    right_in_left = apply(invert(wl), wr[:3, 3])
    assert right_in_left == pytest.approx([world.robot_config.stereo.baseline, 0.0, 0.0], abs=1e-9)
    # Optical z along the arm base x (forward), optical x along -y (right), optical y along -z (down).
    r = (invert(ab) @ wl)[:3, :3]
    assert r == pytest.approx(np.array([[0, 0, 1.0], [-1.0, 0, 0], [0, -1.0, 0]]), abs=1e-9)


def test_hand_camera_looks_along_the_approach_axis(world: World) -> None:
    tool = world.link_transform("tool_link")
    cam = world.link_transform("hand_camera_optical_frame")
    assert cam[:3, 3] == pytest.approx(tool[:3, 3], abs=1e-9)
    assert (tool[:3, :3].T @ cam[:3, :3]) == pytest.approx(TOOL_R_HAND_OPTICAL, abs=1e-9)
    assert cam[:3, 2] == pytest.approx(tool[:3, 0], abs=1e-9)


@pytest.mark.parametrize(
    "camera,distance,lateral",
    [
        ("stereo_left", 0.5, (0.0, 0.0)),
        ("stereo_left", 0.6, (0.08, -0.05)),
        ("stereo_left", 1.0, (-0.2, 0.1)),
        ("fixed_camera", 0.5, (0.0, 0.0)),
        ("fixed_camera", 0.6, (0.08, -0.05)),
        ("fixed_camera", 1.0, (-0.2, 0.1)),
        ("hand_camera", 0.4, (-0.08, 0.04)),
    ],
)
def test_blob_centre_matches_the_projection(world: World, camera: str, distance: float, lateral) -> None:
    world.place_fruit_in_view(camera, distance, lateral, axes_m=(SPHERE_D,) * 3)
    frame = world.render(camera)
    u, v, n = red_blob_centre(frame.rgb)
    assert n > 500
    truth = next(f for f in world.fruits() if f.id == "sweep_0")
    c = apply(invert(frame.world_T_optical), np.array(truth.position))
    cam = frame.model
    expected = silhouette_centre(cam.fx, cam.fy, cam.cx, cam.cy, c, SPHERE_D / 2)
    assert (u, v) == pytest.approx(tuple(expected), abs=0.3), "blob centre vs the sphere's image ellipse"
    projected = cam.project(c[None])[0]
    # The K projection of the centre differs from the ellipse centre only by the perspective shift.
    shift = float(np.linalg.norm(expected - projected))
    assert float(np.hypot(u - projected[0], v - projected[1])) < 0.5 + shift
    if shift < 0.2:
        assert (u, v) == pytest.approx(tuple(projected), abs=0.5)


def test_image_follows_ros_optical_convention(world: World) -> None:
    """+x optical is image right, +y optical is image down (PyBullet renders OpenGL-style: converted)."""
    world.place_fruit_in_view("fixed_camera", 0.8, (0.15, 0.10), axes_m=(SPHERE_D,) * 3)
    u, v, _ = red_blob_centre(world.render("fixed_camera").rgb)
    cam = world.camera("fixed_camera")
    assert u > cam.cx + 100 and v > cam.cy + 50


@pytest.mark.parametrize("z", [0.4, 0.8, 1.3])
def test_stereo_disparity_is_fx_b_over_z(world: World, z: float) -> None:
    """A small marker (1.5 cm: negligible perspective shift) at a known depth in the left optical frame."""
    world.place_fruit_in_view("stereo_left", z, (0.03, -0.02), axes_m=(0.015,) * 3)
    ul, vl, nl = red_blob_centre(world.render("stereo_left").rgb)
    ur, vr, nr = red_blob_centre(world.render("stereo_right").rgb)
    assert nl > 20 and nr > 20
    left = world.camera("stereo_left")
    expected = left.fx * world.robot_config.stereo.baseline / z
    assert ul - ur == pytest.approx(expected, abs=0.3)
    assert vl == pytest.approx(vr, abs=0.2)


def test_render_is_deterministic_and_sized(world: World) -> None:
    world.place_fruit_in_view("hand_camera", 0.3, (0.0, 0.0), axes_m=(SPHERE_D,) * 3)
    a, b = world.render("hand_camera"), world.render("hand_camera")
    assert a.rgb.dtype == np.uint8 and a.rgb.shape == (240, 320, 3)
    assert np.array_equal(a.rgb, b.rgb)
    for cam in CAMERAS:
        m = world.camera(cam)
        assert world.link_transform(f"{cam}_optical_frame").shape == (4, 4)
        assert m.width > 0
