"""Pure tests of the shared camera model and transform helpers."""

from __future__ import annotations

import numpy as np
import pytest
from picker_core.camera import CameraModelError, PinholeCamera, StereoCamera
from picker_core.transforms import (
    BODY_R_OPTICAL,
    StampedTransform,
    TransformError,
    TransformTree,
    apply,
    invert,
    make_transform,
    matrix_to_quaternion,
    quaternion_to_matrix,
    rpy_to_matrix,
)

RNG = np.random.default_rng(7)


def test_project_backproject_round_trip() -> None:
    cam = PinholeCamera(1280, 720, 1199.0, 1199.0, 639.5, 359.5)
    pts = np.column_stack([RNG.uniform(-0.5, 0.5, 200), RNG.uniform(-0.3, 0.3, 200), RNG.uniform(0.2, 2.0, 200)])
    uv = cam.project(pts)
    back = cam.backproject(uv, pts[:, 2])
    assert np.allclose(back, pts, atol=1e-12)
    assert cam.project(np.array([[0.0, 0.0, 1.0]]))[0] == pytest.approx([639.5, 359.5])


def test_projection_rejects_points_behind() -> None:
    cam = PinholeCamera.from_fov(320, 240, np.deg2rad(70))
    with pytest.raises(CameraModelError):
        cam.project(np.array([[0.0, 0.0, -1.0]]))


def test_stereo_disparity_equals_fb_over_z() -> None:
    left = PinholeCamera(1280, 720, 1199.0, 1199.0, 639.5, 359.5)
    right = PinholeCamera(1280, 720, 1199.0, 1199.0, 639.5, 359.5, tx=-1199.0 * 0.0624)
    stereo = StereoCamera(left, right)
    assert stereo.baseline_m == pytest.approx(0.0624)
    p_left = np.array([[0.1, -0.05, 0.9]])
    p_right = p_left - np.array([[0.0624, 0.0, 0.0]])
    d = left.project(p_left)[0, 0] - right.project(p_right)[0, 0]
    assert d == pytest.approx(1199.0 * 0.0624 / 0.9)
    assert stereo.triangulate(left.project(p_left), np.array([d]))[0] == pytest.approx(p_left[0])
    with pytest.raises(CameraModelError):
        stereo.depth_from_disparity(np.array([0.0]))


def test_gl_projection_maps_pixel_centres_like_opencv() -> None:
    cam = PinholeCamera(640, 480, 833.57, 767.02, 310.2, 245.7)
    m = cam.gl_projection_matrix(0.01, 10.0)
    p_opt = np.array([0.07, -0.12, 1.3])
    u, v = cam.project(p_opt[None])[0]
    p_gl = np.array([p_opt[0], -p_opt[1], -p_opt[2], 1.0])  # OpenGL camera: y up, looking down -z
    clip = m @ p_gl
    ndc = clip[:3] / clip[3]
    u_gl = (ndc[0] + 1.0) * cam.width / 2.0 - 0.5
    v_gl = (1.0 - ndc[1]) * cam.height / 2.0 - 0.5
    assert (u_gl, v_gl) == pytest.approx((u, v), abs=1e-9)


def test_quaternion_round_trip_and_inverse() -> None:
    for _ in range(100):
        r = rpy_to_matrix(*RNG.uniform(-np.pi, np.pi, 3))
        q = matrix_to_quaternion(r)
        assert np.linalg.norm(q) == pytest.approx(1.0)
        assert np.allclose(quaternion_to_matrix(q), r, atol=1e-9)
        t = make_transform(RNG.normal(size=3), r)
        assert np.allclose(invert(t) @ t, np.eye(4), atol=1e-12)
    with pytest.raises(ValueError):
        quaternion_to_matrix((0.0, 0.0, 0.0, 0.0))


def test_optical_frame_convention() -> None:
    # A point 1 m ahead of a forward-looking body is at optical z = 1; one to the body's left is at -x.
    body_T_opt = make_transform((0, 0, 0), BODY_R_OPTICAL)
    assert apply(body_T_opt, [0.0, 0.0, 1.0]) == pytest.approx([1.0, 0.0, 0.0])
    assert apply(body_T_opt, [-1.0, 0.0, 0.0]) == pytest.approx([0.0, 1.0, 0.0])
    assert apply(body_T_opt, [0.0, -1.0, 0.0]) == pytest.approx([0.0, 0.0, 1.0])


def test_transform_tree_lookup_via_common_ancestor() -> None:
    tree = TransformTree()
    odom_T_base = make_transform((1.0, 2.0, 0.0), rpy_to_matrix(0, 0, 0.3))
    base_T_cam = make_transform((0.3, 0.0, 0.95), BODY_R_OPTICAL)
    base_T_arm = make_transform((0.0, 0.0, 0.5))
    tree.set_many([StampedTransform("odom", "base_link", odom_T_base, 1.0, False),
                   StampedTransform("base_link", "cam", base_T_cam, 0.0, True),
                   StampedTransform("base_link", "arm", base_T_arm, 1.0, False)])
    assert np.allclose(tree.lookup("odom", "cam"), odom_T_base @ base_T_cam)
    assert np.allclose(tree.lookup("arm", "cam"), invert(base_T_arm) @ base_T_cam)
    assert np.allclose(tree.lookup("cam", "odom"), invert(odom_T_base @ base_T_cam))
    with pytest.raises(TransformError, match="no transform"):
        tree.lookup("map", "cam")
    with pytest.raises(TransformError):
        tree.set(StampedTransform("a", "a", np.eye(4), 0.0, False))
