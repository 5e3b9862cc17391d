"""D-H kinematics of lift + 4 joints: FK vs Shi eq. 3/6, FD Jacobian, DLS, limits, IK, workspace."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.kinematics import (
    JOINT_NAMES,
    TOOL_LINK_R_PALM,
    ArmGeometry,
    KinematicsError,
    UnreachableError,
    base_T_tool_link,
    damped_least_squares,
    dh_frames,
    forward,
    jacobian,
    joint_vector,
    palm_position_closed_form,
    plan_pick,
    saturate_joint_velocity,
    shift_twist_reference,
    solve_approach,
    workspace_monte_carlo,
)
from picker_core.resources import config_file
from picker_core.robot_config import load_robot_config
from servo_fixtures import GEOM


def random_q(rng: np.random.Generator) -> np.ndarray:
    return GEOM.lower_array + rng.random(5) * (GEOM.upper_array - GEOM.lower_array)


def log_rotation(r: np.ndarray) -> np.ndarray:
    """Rotation vector of a small rotation matrix."""
    c = np.clip((np.trace(r) - 1) / 2, -1, 1)
    th = math.acos(c)
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return w * (0.5 if th < 1e-9 else th / (2 * math.sin(th)))


def test_geometry_from_robot_yaml_matches_the_config() -> None:
    assert (
        GEOM.a2 == pytest.approx(0.32) and GEOM.a3 == pytest.approx(0.29) and GEOM.a4 == pytest.approx(0.13)
    )
    assert GEOM.lower[1] == pytest.approx(-3.0) and GEOM.upper[2] == pytest.approx(2.2689)
    assert GEOM.arm_base_z(0.0) == pytest.approx(0.15)
    assert JOINT_NAMES[0] == "lift_joint" and JOINT_NAMES[-1] == "wrist_joint"
    # The typed loader (the nodes' route) and the raw mapping give the same geometry.
    assert ArmGeometry.from_config(load_robot_config()) == ArmGeometry.from_yaml(config_file("robot.yaml")) == GEOM


def test_joint_vector_from_joint_states() -> None:
    names = ["finger_left_joint", *reversed(JOINT_NAMES)]
    q = joint_vector(names, [0.01, 5.0, 4.0, 3.0, 2.0, 1.0])
    assert q is not None and q.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert joint_vector(["finger_left_joint", "finger_right_joint"], [0.0, 0.0]) is None  # not the arm's
    assert joint_vector(list(JOINT_NAMES), [0.0] * 4) is None  # positions missing
    assert joint_vector(list(JOINT_NAMES), [0.0, math.nan, 0.0, 0.0, 0.0]) is None


def test_bad_geometry_and_joint_vectors_raise() -> None:
    with pytest.raises(KinematicsError, match="a2"):
        ArmGeometry.from_robot_config(
            {
                "lift": {"origin_xyz": [0, 0, 0], "range": [0, 1], "max_speed": 1},
                "arm": {
                    "base_offset_xyz": [0, 0, 0],
                    "d1": 0.1,
                    "a2": -1,
                    "a3": 0.3,
                    "a4": 0.1,
                    "waist_range": [-1, 1],
                    "shoulder_range": [0, 1],
                    "elbow_range": [-1, 0],
                    "wrist_range": [-1, 1],
                    "max_joint_speed": [1, 1, 1, 1, 1],
                },
                "gripper": {"palm_offset": 0.0},
            }
        )
    with pytest.raises(KinematicsError, match="5 values"):
        forward(GEOM, [0, 0, 0])
    with pytest.raises(KinematicsError, match="not finite"):
        forward(GEOM, [0, 0, math.nan, 0, 0])


def test_fk_matches_shi_eq3_with_the_y_row_fixed() -> None:
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = random_q(rng)
        np.testing.assert_allclose(forward(GEOM, q)[:3, 3], palm_position_closed_form(GEOM, q), atol=1e-12)
    # Eq. 3's rotation block: x4 = (c1 c234, s1 c234, s234), z4 = (s1, -c1, 0).
    q = np.array([0.3, 0.4, 1.6, -1.5, 0.2])
    a4 = dh_frames(GEOM, q)[-1]
    c1, s1, c234, s234 = math.cos(0.4), math.sin(0.4), math.cos(0.3), math.sin(0.3)
    np.testing.assert_allclose(a4[:3, 0], [c1 * c234, s1 * c234, s234], atol=1e-12)
    np.testing.assert_allclose(a4[:3, 2], [s1, -c1, 0.0], atol=1e-12)


def test_palm_frame_is_camera_optical_with_z_along_the_approach_axis() -> None:
    # Arm facing forward with a horizontal last link: approach = +x, image right = -y (right side), down = -z.
    q = np.array([0.2, 0.0, math.radians(90), math.radians(-90), 0.0])
    t = forward(GEOM, q)
    np.testing.assert_allclose(t[:3, 2], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(t[:3, 0], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(t[:3, 1], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(t[:3, 3], [GEOM.a3 + GEOM.a4, 0, 0.35 + GEOM.d1 + GEOM.a2], atol=1e-12)
    # URDF tool_link: same origin, x = approach.
    tl = base_T_tool_link(GEOM, q)
    np.testing.assert_allclose(tl[:3, :3] @ TOOL_LINK_R_PALM, t[:3, :3], atol=1e-12)
    np.testing.assert_allclose(tl[:3, 3], t[:3, 3], atol=1e-12)


def test_geometric_jacobian_matches_finite_differences() -> None:
    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(20):
        q = random_q(rng)
        jac = jacobian(GEOM, q)
        t0 = forward(GEOM, q)
        for i in range(5):
            dq = np.zeros(5)
            dq[i] = h
            tp, tm = forward(GEOM, q + dq), forward(GEOM, q - dq)
            v = (tp[:3, 3] - tm[:3, 3]) / (2 * h)
            w = (log_rotation(tp[:3, :3] @ t0[:3, :3].T) - log_rotation(tm[:3, :3] @ t0[:3, :3].T)) / (2 * h)
            np.testing.assert_allclose(jac[:3, i], v, atol=1e-6)
            np.testing.assert_allclose(jac[3:, i], w, atol=1e-6)


def test_jacobian_rank_is_four_the_camera_cannot_roll_or_slide_sideways() -> None:
    q = np.array([0.3, 0.5, 1.7, -1.6, 0.1])
    jac = jacobian(GEOM, q)
    s = np.linalg.svd(jac, compute_uv=False)
    assert s[3] > 1e-2 and s[4] < 1e-9
    # Roll about the approach axis is not in the range of J.
    z_app = forward(GEOM, q)[:3, 2]
    roll = np.concatenate([np.zeros(3), z_app])
    qd = damped_least_squares(jac, roll, 1e-4)
    assert np.linalg.norm(jac @ qd - roll) > 0.5


def test_shifted_reference_is_the_velocity_of_a_point_on_the_palm() -> None:
    rng = np.random.default_rng(3)
    q, qd = random_q(rng), rng.normal(size=5)
    offset_palm = np.array([0.0, 0.0, 0.12])  # 12 cm ahead of the palm along the approach axis
    h = 1e-6

    def point(qq: np.ndarray) -> np.ndarray:
        t = forward(GEOM, qq)
        return t[:3, 3] + t[:3, :3] @ offset_palm

    fd = (point(q + h * qd) - point(q - h * qd)) / (2 * h)
    offset_b = forward(GEOM, q)[:3, :3] @ offset_palm
    np.testing.assert_allclose(shift_twist_reference(jacobian(GEOM, q), offset_b)[:3] @ qd, fd, atol=1e-6)


def test_dls_solves_a_reachable_task_and_damping_shrinks_the_step() -> None:
    rng = np.random.default_rng(4)
    q = np.array([0.3, 0.5, 1.7, -1.6, 0.1])
    jac = jacobian(GEOM, q)
    qd_true = rng.normal(size=5)
    task = jac @ qd_true
    qd = damped_least_squares(jac, task, 1e-6)
    np.testing.assert_allclose(jac @ qd, task, atol=1e-6)
    assert np.linalg.norm(damped_least_squares(jac, task, 1.0)) < np.linalg.norm(qd)
    with pytest.raises(KinematicsError, match="damping"):
        damped_least_squares(jac, task, -1.0)


def test_saturation_respects_speed_and_joint_limits() -> None:
    q = GEOM.mid_configuration()
    qd, rep = saturate_joint_velocity(GEOM, q, [10.0, 0.1, 0.1, 0.1, 0.1], 0.033)
    assert rep.limited_by_speed
    assert np.all(np.abs(qd) <= GEOM.max_speed_array + 1e-12)
    np.testing.assert_allclose(qd / qd[0], [1, 0.01, 0.01, 0.01, 0.01])  # direction kept
    # At the upper shoulder limit, pushing further is stopped, moving back is allowed.
    q2 = q.copy()
    q2[2] = GEOM.upper[2]
    qd2, rep2 = saturate_joint_velocity(GEOM, q2, [0, 0, 0.5, 0, 0], 0.033)
    assert qd2[2] == 0.0 and rep2.limited_by_joint_range == (2,)
    qd3, _ = saturate_joint_velocity(GEOM, q2, [0, 0, -0.5, 0, 0], 0.033)
    assert qd3[2] == pytest.approx(-0.5)
    qd4, _ = saturate_joint_velocity(GEOM, q, [math.nan, 0.1, 0, 0, 0], 0.033)
    assert qd4[0] == 0.0 and qd4[1] == pytest.approx(0.1)


def test_ik_round_trip_puts_the_target_on_the_horizontal_approach_axis() -> None:
    rng = np.random.default_rng(5)
    n_ok = 0
    for _ in range(60):
        side = rng.choice([-1.0, 1.0])
        target = np.array([rng.uniform(-0.2, 0.2), side * rng.uniform(0.3, 0.5), rng.uniform(0.5, 1.5)])
        plan = plan_pick(GEOM, target, [0.10, 0.045])
        assert 0.15 - 1e-9 <= plan.height_above_arm_base <= 0.45 + 1e-9
        for sol in plan.solutions:
            t = forward(GEOM, sol.q)
            assert abs(t[2, 2]) < 1e-9  # horizontal approach
            np.testing.assert_allclose(t[:3, 3] + sol.standoff * t[:3, 2], target, atol=1e-9)
            q = np.asarray(sol.q)
            assert np.all(q >= GEOM.lower_array - 1e-12) and np.all(q <= GEOM.upper_array + 1e-12)
            assert sol.q[0] == pytest.approx(plan.lift)
        n_ok += 1
    assert n_ok == 60


def test_ik_reports_why_a_target_is_unreachable() -> None:
    with pytest.raises(UnreachableError, match="reach"):
        plan_pick(GEOM, [0.0, 1.5, 1.0], [0.10, 0.045])
    with pytest.raises(UnreachableError, match="waist"):
        plan_pick(GEOM, [-0.5, -0.01, 1.0], [0.10, 0.045])
    with pytest.raises(UnreachableError, match="not finite"):
        plan_pick(GEOM, [0.0, math.nan, 1.0], [0.10])
    r = solve_approach(GEOM, [0.0, 0.4, 1.0], 0.1, lift=5.0)
    assert isinstance(r, str) and "lift" in r


def test_workspace_monte_carlo_covers_the_pick_box_distances() -> None:
    pts = workspace_monte_carlo(GEOM, np.random.default_rng(6), n=4000, waist_range=(-1.396, 1.396))
    assert pts.shape == (4000, 3)
    radial = np.hypot(pts[:, 0], pts[:, 1])
    # Shi Fig. 13 / eq. 7: the 30-50 cm pick distances lie inside the sampled reach.
    assert radial.min() < 0.30 and radial.max() > 0.50
    # Azimuth of the arm plane within the waist range (r < 0: the palm reaches back over the waist axis).
    az = np.arctan2(pts[:, 1], pts[:, 0])
    az_back = np.arctan2(-pts[:, 1], -pts[:, 0])
    assert np.all((np.abs(az) <= 1.396 + 1e-9) | (np.abs(az_back) <= 1.396 + 1e-9))
    # Deterministic for a seed.
    np.testing.assert_array_equal(
        pts, workspace_monte_carlo(GEOM, np.random.default_rng(6), n=4000, waist_range=(-1.396, 1.396))
    )
