"""Settling-time bound of the terminal sliding-mode laws (Mehta 2019 eq. 17, 32, 35; Bhat & Bernstein).

For de/dt = -L sig(e)^a (component-wise |e_i|^a sgn e_i, a in (0, 1)) and V = 0.5 ||e||^2:
dV/dt = -L sum |e_i|^(a+1) <= -L ||e||^(a+1) = -L (2V)^mu with mu = (a + 1)/2 (the p-norm with p = a+1 < 2
dominates the 2-norm). Integrating gives t <= V(0)^(1-mu) / (L 2^mu (1 - mu)). The paper's mu2 = a2 + 1 and
mu3 = a3 + 1 make 1 - mu negative and V_xy = 0.5 e1^T e2 is a typo (see the digest); the depth ratio xi
is taken as 1 (Proposition 1: z_hat >= z makes the real loop faster).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from picker_core.servo.types import ServoError


def mu_of(alpha: float) -> float:
    if not 0.0 < alpha < 1.0:
        raise ServoError(f"terminal sliding-mode exponent must be in (0, 1), got {alpha}")
    return 0.5 * (alpha + 1.0)


def settling_time_bound(error: ArrayLike, gain: float, alpha: float) -> float:
    """Upper bound (s) on the time for `error` to reach 0 under de/dt = -gain sig(e)^alpha."""
    if not gain > 0.0:
        raise ServoError(f"sliding-mode gain must be > 0, got {gain}")
    mu = mu_of(alpha)
    e = np.asarray(error, dtype=float).reshape(-1)
    v0 = 0.5 * float(e @ e)
    if not math.isfinite(v0):
        return math.nan
    return float(v0 ** (1.0 - mu) / (gain * 2.0**mu * (1.0 - mu)))


def sig(error: ArrayLike, alpha: float) -> np.ndarray:
    """diag(|e|^alpha) sgn(e)."""
    e = np.asarray(error, dtype=float)
    return np.sign(e) * np.abs(e) ** alpha
