"""Rotation error e_w = u*theta that points the optical axis at the global estimate (Mehta eq. 12-16).

u = unit(m') x z and theta = acos(<unit(m'), z>), where m' is the estimate in the camera frame. Derived
sign (tests/unit/test_servo_rotation.py checks it by finite differences): with the camera body angular
velocity w (camera frame) and a fixed target, d(theta)/dt = u . w, hence e^T de/dt = e^T w exactly, which
is all the Lyapunov proofs of both papers use (e^T L_w = e^T). So w = -k e decreases the error: Mehta 2014
eq. 15 (de = L_w w) has the right sign, Mehta 2019 eq. 9 (de = -L_w w) the opposite one. Note that L_w of
eq. 16 is the theta*u Jacobian of a full 3-D rotation; for this 2-D pointing error it is exact only in the
e^T-direction (the component of de/dt along e), not component-wise.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_core.servo.types import ServoError

FloatArray = NDArray[np.float64]
Z_AXIS = np.array([0.0, 0.0, 1.0])


def pointing_error(estimate_cam: ArrayLike) -> FloatArray:
    """e_w = u*theta (rad) for the target direction `estimate_cam` in the camera optical frame."""
    m = np.asarray(estimate_cam, dtype=float).reshape(3)
    n = float(np.linalg.norm(m))
    if not (math.isfinite(n) and n > 0.0):
        raise ServoError(f"target direction must be finite and non-zero, got {m}")
    m = m / n
    c = np.array([m[1], -m[0], 0.0])  # m x z
    s = math.hypot(float(m[0]), float(m[1]))
    theta = math.atan2(s, float(m[2]))
    if s < 1e-12:
        if m[2] > 0:
            return np.zeros(3)
        raise ServoError("target is straight behind the camera: the rotation axis is undefined (theta = pi)")
    return np.asarray(c / s * theta, dtype=float)


def sinc(x: float) -> float:
    """Unnormalised sinc sin(x)/x."""
    return 1.0 if abs(x) < 1e-9 else math.sin(x) / x


def skew(a: ArrayLike) -> FloatArray:
    v = np.asarray(a, dtype=float).reshape(3)
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def l_omega(e_omega: ArrayLike) -> FloatArray:
    """Eq. 16: L_w = I - (theta/2)[u]x + (1 - sinc(theta)/sinc^2(theta/2)) [u]x^2."""
    e = np.asarray(e_omega, dtype=float).reshape(3)
    theta = float(np.linalg.norm(e))
    if theta < 1e-12:
        return np.eye(3)
    ux = skew(e / theta)
    return np.eye(3) - 0.5 * theta * ux + (1.0 - sinc(theta) / sinc(0.5 * theta) ** 2) * (ux @ ux)
