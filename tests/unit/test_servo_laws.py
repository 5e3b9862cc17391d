"""Rotation error, settling-time bound, the three laws' closed loops, twist -> joint mapping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.camera import PinholeCamera
from picker_core.image_jacobian import point_interaction
from picker_core.kinematics import ArmGeometry, forward, plan_pick
from picker_core.servo.bounds import mu_of, settling_time_bound, sig
from picker_core.servo.laws import (
    MehtaExp,
    MehtaExpGains,
    MehtaTsmc,
    MehtaTsmcGains,
    ShiP,
    gains_with,
    make_controller,
)
from picker_core.servo.mapping import (
    MappingParams,
    achieved_camera_twist,
    camera_to_tool_twist,
    command_joint_velocity,
    joint_velocity_for_twist,
)
from picker_core.servo.rig import KinematicRig
from picker_core.servo.rotation import l_omega, pointing_error
from picker_core.servo.types import ImageFeatures, ServoCommand, ServoError, ServoObservation
from picker_core.transforms import invert
from servo_fixtures import GEOM, HAND

H = 1e-6


def test_pointing_error_sign_and_exact_lyapunov_identity() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        m = np.array([*rng.uniform(-0.6, 0.6, 2), 1.0])
        e = pointing_error(m)
        assert np.linalg.norm(e) == pytest.approx(math.acos(m[2] / np.linalg.norm(m)))
        assert e[2] == 0.0
        for w in np.eye(3):
            # Camera turning with w (camera frame): a fixed target moves by -w x m in the camera frame.
            de = (pointing_error(m - H * np.cross(w, m)) - pointing_error(m + H * np.cross(w, m))) / (2 * H)
            assert e @ de == pytest.approx(e @ w, abs=1e-7)  # e^T de/dt = e^T w (both papers' proofs)
            assert e @ l_omega(e) @ w == pytest.approx(e @ w, abs=1e-12)  # e^T L_w = e^T
    # Small angles: de/dt ~ +w for w across the optical axis (Mehta 2014 eq. 15's sign, not 2019 eq. 9's).
    m = np.array([0.01, -0.02, 1.0])
    wx = np.array([1.0, 0.0, 0.0])
    de = (pointing_error(m - H * np.cross(wx, m)) - pointing_error(m + H * np.cross(wx, m))) / (2 * H)
    assert de[0] == pytest.approx(1.0, abs=1e-3)
    with pytest.raises(ServoError, match="behind"):
        pointing_error([0.0, 0.0, -1.0])


def test_lomega_is_the_papers_eq16() -> None:
    e = np.array([0.3, -0.4, 0.0])
    th = 0.5
    u = e / th
    ux = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    sinc = math.sin(th) / th
    sinc2 = (math.sin(th / 2) / (th / 2)) ** 2
    np.testing.assert_allclose(l_omega(e), np.eye(3) - th / 2 * ux + (1 - sinc / sinc2) * ux @ ux, atol=1e-12)
    assert np.linalg.det(l_omega(e)) == pytest.approx(1.0 / (math.sin(th / 2) / (th / 2)) ** 2)


def test_bound_is_exact_for_a_scalar_and_conservative_for_vectors() -> None:
    lam, a = 3.0, 0.5
    # Scalar: e(t) reaches 0 at |e0|^(1-a) / (lam (1-a)); the bound equals it (mu = (a+1)/2).
    assert settling_time_bound([4.0], lam, a) == pytest.approx(4.0**0.5 / (lam * 0.5))
    # Vector: integrate de = -lam sig(e)^a finely; settling happens before the bound.
    e = np.array([30.0, -12.0])
    bound = settling_time_bound(e, lam, a)
    t, dt = 0.0, 1e-4
    while np.linalg.norm(e) > 1e-6 and t < 2 * bound:
        e = e - dt * lam * sig(e, a)
        t += dt
    assert t <= bound
    assert t > 0.6 * bound  # and not absurdly loose
    assert mu_of(0.5) == 0.75
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(ServoError, match=r"\(0, 1\)"):
            mu_of(bad)
    with pytest.raises(ServoError, match="gain"):
        settling_time_bound([1.0], 0.0, 0.5)


def twist_of(cmd: ServoCommand) -> np.ndarray:
    assert cmd.camera_twist is not None
    return cmd.camera_twist


def obs(u: float, v: float, area: float, est: np.ndarray | None) -> ServoObservation:
    return ServoObservation(features=ImageFeatures(u=u, v=v, area=area), estimate_cam=est)


def test_tsmc_translation_gives_the_designed_image_dynamics() -> None:
    g = MehtaTsmcGains(depth_margin=0.0)
    law = MehtaTsmc(HAND, g)
    p = np.array([HAND.cx + 35.0, HAND.cy - 20.0])
    z = 0.12
    cmd = law.translation_step(obs(p[0], p[1], 1.0, np.array([0.01, 0.0, z])), 0.033)
    assert cmd.camera_twist is not None
    pdot = point_interaction(HAND, p, z) @ cmd.camera_twist
    e = p - np.array([HAND.cx, HAND.cy])
    np.testing.assert_allclose(pdot, -g.lam_xy * sig(e, g.alpha3), rtol=1e-9)  # eq. 28 with xi = 1
    assert cmd.camera_twist[2] == pytest.approx(g.lam_z * (z - g.depth_offset) ** g.alpha2)  # eq. 24
    t_xy, t_z = law.translation_bound(e, z - g.depth_offset)
    assert cmd.time_bound == pytest.approx(max(t_xy, t_z))
    # The depth margin makes xi >= 1: a faster image loop than the bound assumes.
    law2 = MehtaTsmc(HAND, MehtaTsmcGains(depth_margin=0.03))
    cmd2 = law2.translation_step(obs(p[0], p[1], 1.0, np.array([0, 0, z])), 0.033)
    pdot2 = point_interaction(HAND, p, z) @ twist_of(cmd2)
    assert np.all(np.abs(pdot2) > np.abs(pdot))


def test_tsmc_rotation_decreases_v_at_the_sliding_mode_rate() -> None:
    law = MehtaTsmc(HAND, MehtaTsmcGains(lam_w=2.0, alpha1=0.5))
    e = np.array([0.2, -0.1, 0.0])
    w = twist_of(law.rotation_step(e, 0.01))[3:]
    # dV/dt = e^T w = -lam sum |e_i|^(a+1)
    assert e @ w == pytest.approx(-2.0 * np.sum(np.abs(e) ** 1.5))
    assert law.rotation_bound(e) == pytest.approx(settling_time_bound(e, 2.0, 0.5))


def test_mehta_exp_eq27_solves_the_eq25_26_implicit_law() -> None:
    g = MehtaExpGains()
    law = MehtaExp(HAND, g)
    p = np.array([HAND.cx - 25.0, HAND.cy + 40.0])
    z_hat = 0.09
    cmd = law.translation_step(obs(p[0], p[1], 1.0, np.array([0.0, 0.0, z_hat])), 0.033)
    v = cmd.camera_twist
    assert v is not None and np.all(v[3:] == 0)
    # eq. 20-21: v_cz = -k_pv2 / (1 + alpha k_dv2) (z_d - alpha z_hat) > 0: approach.
    assert v[2] == pytest.approx(-g.k_pv2 / (1 + g.alpha * g.k_dv2) * (g.z_d - g.alpha * z_hat)) and v[2] > 0
    # eq. 25: v_c1 = -k_pv1 e_v1 + k'_dv1 pdot with pdot from the derived Jacobian at depth z_hat.
    pdot = point_interaction(HAND, p, z_hat)[:, :3] @ v[:3]
    e_v1 = np.array([HAND.cx, HAND.cy]) - p
    np.testing.assert_allclose(v[:2], -g.k_pv1 * e_v1 + g.k_dv1 * pdot, atol=1e-12)
    # The image error shrinks.
    assert pdot @ (p - np.array([HAND.cx, HAND.cy])) < 0
    # Rotation PD (eq. 17): dV/dt = -k_pw/(1 + k_dw) |e|^2 exactly.
    e = np.array([0.1, 0.25, 0.0])
    w = twist_of(law.rotation_step(e, 0.01))[3:]
    assert e @ w == pytest.approx(-g.k_pw / (1 + g.k_dw) * (e @ e))


def test_shi_p_signs_move_each_deviation_towards_zero() -> None:
    """On the arm itself: each joint of Shi's law reduces the deviation it is paired with."""
    fruit = np.array([0.05, -0.42, 1.0])
    plan = plan_pick(GEOM, fruit, [0.10, 0.045])
    q0 = np.asarray(plan.solutions[0].q)
    law = ShiP(HAND)
    # Put the fruit off-centre (right and below) by aiming at a shifted point.
    rig = KinematicRig(GEOM, HAND, fruit + np.array([0.0, -0.015, -0.012]), 0.035, q0)

    def features(q: np.ndarray) -> tuple[float, float, float]:
        cam_T_base = invert(forward(GEOM, q))
        c = cam_T_base[:3, :3] @ rig.fruit + cam_T_base[:3, 3]
        uv = HAND.project(c)[0]
        return float(uv[0]), float(uv[1]), math.pi * (HAND.fx * 0.035 / c[2]) ** 2

    u, v, a = features(q0)
    assert u > HAND.cx and v > HAND.cy  # right and below
    qd = law.translation_step(obs(u, v, a, None), 0.033).joint_velocity
    assert qd is not None and qd[1] < 0 and qd[3] < 0 and qd[2] < 0
    for joint, idx in ((1, 0), (3, 1)):
        q1 = q0.copy()
        q1[joint] += 0.01 * qd[joint]
        before = (u - HAND.cx, v - HAND.cy)[idx]
        after = (features(q1)[0] - HAND.cx, features(q1)[1] - HAND.cy)[idx]
        assert abs(after) < abs(before)
    q1 = q0.copy()
    q1[2] += 0.01 * qd[2]
    assert features(q1)[2] > a  # the shoulder brings the fruit closer: the area grows


def test_factory_and_gain_validation() -> None:
    for name in ("shi_p", "mehta_exp", "mehta_tsmc"):
        assert make_controller(name, HAND).name == name
    with pytest.raises(ServoError, match="unknown controller"):
        make_controller("pid", HAND)
    with pytest.raises(ServoError, match="unknown mehta_tsmc gain"):
        gains_with("mehta_tsmc", {"lambda": 1.0})
    assert gains_with("mehta_tsmc", {"lam_xy": 5.0}).lam_xy == 5.0
    with pytest.raises(ServoError, match=r"\(0, 1\)"):
        MehtaTsmc(HAND, MehtaTsmcGains(alpha2=1.2))
    with pytest.raises(ServoError, match="finite hand-camera features"):
        MehtaTsmc(HAND).translation_step(ServoObservation(features=None, estimate_cam=np.ones(3)), 0.03)
    with pytest.raises(ServoError, match="exactly one"):
        ServoCommand(camera_twist=None, joint_velocity=None)


# ---------------------------------------------------------------------------------------------- mapping


def q_pre() -> np.ndarray:
    return np.asarray(plan_pick(GEOM, [0.05, 0.42, 1.0], [0.10, 0.045]).solutions[0].q)


def test_camera_to_tool_twist_matches_a_rigid_offset() -> None:
    tc = np.eye(4)
    tc[:3, 3] = [0.0, 0.02, 0.01]
    tw = np.array([0.1, 0.0, 0.05, 0.0, 0.3, 0.0])
    out = camera_to_tool_twist(tw, tc)
    np.testing.assert_allclose(out[3:], tw[3:])
    np.testing.assert_allclose(out[:3], tw[:3] + np.cross(tc[:3, 3], tw[3:]))
    np.testing.assert_allclose(camera_to_tool_twist(tw, np.eye(4)), tw)


def test_reachable_twist_is_realised_exactly() -> None:
    q = q_pre()
    tw = np.array([0.0, 0.01, 0.05, 0.2, 0.0, 0.0])  # down, forward, pitch: all in the arm's plane
    qd = joint_velocity_for_twist(GEOM, q, tw, None, MappingParams(damping=1e-6))
    np.testing.assert_allclose(achieved_camera_twist(GEOM, q, qd), tw, atol=1e-5)


def test_sideways_twist_keeps_the_target_image_motion() -> None:
    """v_x cannot be done without yaw; the target's image velocity is still the commanded one."""
    q = q_pre()
    tw = np.array([0.02, 0.0, 0.0, 0.0, 0.0, 0.0])
    target = np.array([0.004, 0.0, 0.10])
    qd = joint_velocity_for_twist(GEOM, q, tw, target, MappingParams())
    got = achieved_camera_twist(GEOM, q, qd)
    uv = HAND.project(target)[0]
    want_pdot = point_interaction(HAND, uv, target[2]) @ tw
    got_pdot = point_interaction(HAND, uv, target[2]) @ got
    np.testing.assert_allclose(got_pdot, want_pdot, rtol=0.05, atol=0.5)
    assert abs(got[4]) > 0.01  # it yawed (about the camera y axis) to produce the sideways image motion


def test_saturated_commands_never_exceed_the_limits() -> None:
    q = q_pre()
    rng = np.random.default_rng(3)
    for _ in range(50):
        qd, _ = command_joint_velocity(GEOM, q, rng.normal(0, 5, 5), 1 / 30, MappingParams())
        assert np.all(np.abs(qd) <= GEOM.max_speed_array + 1e-12)


def test_geometry_fixture_is_the_config() -> None:
    assert isinstance(GEOM, ArmGeometry) and isinstance(HAND, PinholeCamera)
    assert HAND.width == 320 and HAND.height == 240
