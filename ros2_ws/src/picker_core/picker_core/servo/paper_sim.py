"""Numerical reproduction of the papers' simulations (Mehta & Burks 2014 §6, Mehta et al. 2019 §5).

A free-flying camera-in-hand (the papers' kinematic model: the commanded camera twist is realised
exactly), units millimetres, seconds, pixels as in the papers. Initial pose t_r, R_r (eq. 52 / 36);
A = [[7000 0 320] [0 7000 240] [0 0 1]] (eq. 56); fruit/estimate pairs of eq. 53-55; pixel noise
0.5 px (2014) or 1 px (2019). The rotation stage uses only the estimate (eq. 12); the translation stage
uses noisy pixels of the true fruit and the estimated depth; it ends when the proximity sensor sees the
fruit (true depth <= stop_depth). Pure, ROS-free; ground truth is used only to render pixels and to score.

Settling for the bound check: rotation settles when ||e_w|| <= rot_tol (the switch to translation);
the image error settles at the first time after which the noise-free pixel error stays <= settle_px;
depth settles at the proximity stop. A run is within the bound when
t_rot <= t'_w and max(t_xy, t_stop) <= max(t'_xy, t'_z) (bounds evaluated at each stage's start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_core.camera import PinholeCamera
from picker_core.servo.laws import MehtaExp, MehtaExpGains, MehtaTsmc, MehtaTsmcGains, ServoController
from picker_core.servo.rotation import pointing_error, skew
from picker_core.servo.types import ImageFeatures, ServoError, ServoObservation

FloatArray = NDArray[np.float64]

T_R_MM = np.array([20.0, 60.0, 1500.0])
R_R = np.array([[0.4698, -0.1955, 0.8608], [0.1710, 0.9769, 0.1285], [-0.8660, 0.0868, 0.4924]])
PAPER_CAMERA = PinholeCamera(width=640, height=480, fx=7000.0, fy=7000.0, cx=320.0, cy=240.0)
# Eq. 53-55: (true fruit O*, estimate m_b') in the base frame (mm).
PAIRS_2014: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = (
    ((525.0, 375.0, 2450.0), (500.0, 400.0, 2500.0)),
    ((190.0, 295.0, 1860.0), (200.0, 300.0, 1900.0)),
    ((375.0, 35.0, 2155.0), (400.0, 50.0, 2200.0)),
)
FRUIT_2019 = (500.0, 400.0, 2500.0)


def orthonormalize(r: ArrayLike) -> FloatArray:
    """Nearest rotation matrix (the paper prints R_r with 4 decimals)."""
    u, _, vt = np.linalg.svd(np.asarray(r, dtype=float))
    out = u @ vt
    if np.linalg.det(out) < 0:
        raise ServoError("R_r is not close to a rotation")
    return np.asarray(out, dtype=float)


def rodrigues(w_dt: FloatArray) -> FloatArray:
    th = float(np.linalg.norm(w_dt))
    if th < 1e-12:
        return np.eye(3) + skew(w_dt)
    k = skew(w_dt / th)
    return np.eye(3) + math.sin(th) * k + (1.0 - math.cos(th)) * (k @ k)


@dataclass(frozen=True)
class PaperRun:
    """Time series of one run (mm, px, rad, s) and its settling/bound figures."""

    t: FloatArray
    phase: NDArray[np.int8]  # 0 rotation, 1 translation
    e_omega: FloatArray  # (N, 3)
    e_v: FloatArray  # (N, 3): p - p_d (px, measured) and the depth error of the law (mm)
    pixel_true: FloatArray  # (N, 2) noise-free projection of the true fruit
    position: FloatArray  # (N, 3) camera position in the base frame (mm)
    twist: FloatArray  # (N, 6) camera body twist [v (mm/s); w (rad/s)]
    t_rotation: float  # rotation-stage duration (s)
    t_xy_settle: float  # from translation start (s); inf if never settled
    t_stop: float  # from translation start to the proximity stop (s); inf if never
    bound_rotation: float  # t'_w at the rotation start (s; NaN for laws without a bound)
    bound_translation: float  # max(t'_xy, t'_z) at the translation start (s; NaN without a bound)
    final_pixel_error: float  # noise-free (px)
    final_position_error_mm: float  # distance of the fruit from the optical axis at the stop (mm)

    @property
    def reached(self) -> bool:
        return math.isfinite(self.t_stop)

    @property
    def within_bound(self) -> bool:
        if not (math.isfinite(self.bound_rotation) and math.isfinite(self.bound_translation)):
            return False
        return (
            self.t_rotation <= self.bound_rotation
            and max(self.t_xy_settle, self.t_stop) <= self.bound_translation
        )


def simulate(
    controller: ServoController,
    fruit_mm: ArrayLike,
    estimate_mm: ArrayLike,
    rng: np.random.Generator,
    noise_px: float,
    dt: float = 2e-3,
    t_max: float = 10.0,
    rot_tol: float = 1e-3,
    stop_depth_mm: float = 60.0,
    settle_px: float = 3.0,
    camera: PinholeCamera = PAPER_CAMERA,
    t_r: ArrayLike = T_R_MM,
    r_r: ArrayLike = R_R,
) -> PaperRun:
    """Rotation stage, then translation stage, of one law on the free-flying camera."""
    fruit = np.asarray(fruit_mm, dtype=float).reshape(3)
    est = np.asarray(estimate_mm, dtype=float).reshape(3)
    rot = orthonormalize(r_r)
    pos = np.asarray(t_r, dtype=float).reshape(3).copy()
    n_max = int(math.ceil(t_max / dt)) + 1
    ts, phases, ews, evs, pix, poss, tws = [], [], [], [], [], [], []
    phase = 0
    t = 0.0
    t_rot = math.inf
    t_stop = math.inf
    bound_rot = math.nan
    bound_tr = math.nan
    settled_since: float | None = None
    t_trans0 = math.nan
    tsmc = controller if isinstance(controller, MehtaTsmc) else None
    for _ in range(n_max):
        est_cam = rot.T @ (est - pos)
        fruit_cam = rot.T @ (fruit - pos)
        e_w = pointing_error(est_cam)
        p_true = np.array(
            [
                camera.fx * fruit_cam[0] / fruit_cam[2] + camera.cx,
                camera.fy * fruit_cam[1] / fruit_cam[2] + camera.cy,
            ]
        )
        if phase == 0:
            if tsmc is not None and not math.isfinite(bound_rot):
                bound_rot = tsmc.rotation_bound(e_w)
            if float(np.linalg.norm(e_w)) <= rot_tol:
                phase, t_rot, t_trans0 = 1, t, t
        if phase == 1:
            if fruit_cam[2] <= stop_depth_mm:
                t_stop = t - t_trans0
                break
            p_meas = p_true + rng.normal(0.0, noise_px, 2)
            obs = ServoObservation(
                features=ImageFeatures(u=float(p_meas[0]), v=float(p_meas[1]), area=1.0), estimate_cam=est_cam
            )
            cmd = controller.translation_step(obs, dt)
            if tsmc is not None and not math.isfinite(bound_tr):
                e1, e2, _ = tsmc.errors(obs)
                bound_tr = max(tsmc.translation_bound(e1, e2))
            err_true = float(np.hypot(p_true[0] - camera.cx, p_true[1] - camera.cy))
            if err_true <= settle_px:
                if settled_since is None:
                    settled_since = t - t_trans0
            else:
                settled_since = None
        else:
            cmd = controller.rotation_step(e_w, dt)
        twist = cmd.camera_twist if cmd.camera_twist is not None else np.zeros(6)
        ts.append(t)
        phases.append(phase)
        ews.append(e_w)
        evs.append(cmd.e_v if phase == 1 else np.full(3, math.nan))
        pix.append(p_true)
        poss.append(pos.copy())
        tws.append(twist)
        # Exact body-twist integration (the papers' kinematic camera).
        pos = pos + rot @ twist[:3] * dt
        rot = rot @ rodrigues(twist[3:] * dt)
        t += dt
    fruit_cam = rot.T @ (fruit - pos)
    final_px = float(
        np.hypot(camera.fx * fruit_cam[0] / fruit_cam[2], camera.fy * fruit_cam[1] / fruit_cam[2])
    )
    return PaperRun(
        t=np.array(ts),
        phase=np.array(phases, dtype=np.int8),
        e_omega=np.array(ews),
        e_v=np.array(evs),
        pixel_true=np.array(pix),
        position=np.array(poss),
        twist=np.array(tws),
        t_rotation=t_rot,
        t_xy_settle=settled_since if settled_since is not None else math.inf,
        t_stop=t_stop,
        bound_rotation=bound_rot,
        bound_translation=bound_tr,
        final_pixel_error=final_px,
        final_position_error_mm=float(np.hypot(fruit_cam[0], fruit_cam[1])),
    )


def run_2014(seed: int, dt: float = 2e-3) -> list[PaperRun]:
    """The three fruit/estimate pairs of eq. 53-55, gains eq. 57, 0.5 px noise."""
    law = MehtaExp(PAPER_CAMERA, MehtaExpGains.paper())
    rng = np.random.default_rng(seed)
    return [simulate(law, f, e, rng, noise_px=0.5, dt=dt) for f, e in PAIRS_2014]


def run_2019(seed: int, dt: float = 2e-3) -> PaperRun:
    """§5: O* = [500 400 2500] mm (estimate = O*), 1 px noise."""
    law = MehtaTsmc(PAPER_CAMERA, MehtaTsmcGains.paper())
    return simulate(law, FRUIT_2019, FRUIT_2019, np.random.default_rng(seed), noise_px=1.0, dt=dt)


def random_case(rng: np.random.Generator, spread_mm: float = 200.0) -> tuple[FloatArray, FloatArray]:
    """A fruit near the paper's O* and an estimate that overestimates its depth by 0-3 % along the initial
    line of sight (Remark 2: z_hat >= z) with up to 1 % lateral error."""
    fruit = np.asarray(FRUIT_2019) + rng.uniform(-spread_mm, spread_mm, 3)
    ray = fruit - T_R_MM
    dist = float(np.linalg.norm(ray))
    lateral = rng.normal(size=3)
    lateral -= (lateral @ ray) / dist**2 * ray
    lateral *= rng.uniform(0.0, 0.01) * dist / max(float(np.linalg.norm(lateral)), 1e-12)
    est = fruit + rng.uniform(0.0, 0.03) * ray + lateral
    return fruit, est


@dataclass(frozen=True)
class BatchOutcome:
    """Per-run settling figures of `simulate_tsmc_batch` (same definitions as PaperRun)."""

    t_rotation: FloatArray
    t_xy_settle: FloatArray
    t_stop: FloatArray
    bound_rotation: FloatArray
    bound_translation: FloatArray

    @property
    def reached(self) -> NDArray[np.bool_]:
        return np.isfinite(self.t_stop)

    @property
    def within_bound(self) -> NDArray[np.bool_]:
        settle = np.maximum(self.t_xy_settle, self.t_stop)
        return (self.t_rotation <= self.bound_rotation) & (settle <= self.bound_translation) & self.reached


def simulate_tsmc_batch(
    gains: MehtaTsmcGains,
    fruits_mm: ArrayLike,
    estimates_mm: ArrayLike,
    rng: np.random.Generator,
    noise_px: float,
    dt: float = 2e-3,
    t_max: float = 10.0,
    rot_tol: float = 1e-3,
    stop_depth_mm: float = 60.0,
    settle_px: float = 3.0,
    camera: PinholeCamera = PAPER_CAMERA,
) -> BatchOutcome:
    """`simulate` with MehtaTsmc for many runs at once (numpy over runs; the same equations, eq. 11, 24,
    27, 17, 32, 35). tests/unit/test_servo_paper.py checks it against the scalar `simulate`."""
    fr = np.asarray(fruits_mm, dtype=float).reshape(-1, 3)
    es = np.asarray(estimates_mm, dtype=float).reshape(-1, 3)
    n = len(fr)
    g = gains
    rot = np.repeat(orthonormalize(R_R)[None], n, axis=0)
    pos = np.repeat(T_R_MM[None], n, axis=0).astype(float)
    phase = np.zeros(n, dtype=np.int8)  # 0 rotation, 1 translation, 2 done
    t_rot = np.full(n, np.inf)
    t_stop = np.full(n, np.inf)
    settled = np.full(n, np.nan)
    bound_rot = np.full(n, np.nan)
    bound_tr = np.full(n, np.nan)
    c = np.array([camera.cx, camera.cy])
    f = np.array([camera.fx, camera.fy])
    mu1, mu2, mu3 = (0.5 * (a + 1.0) for a in (g.alpha1, g.alpha2, g.alpha3))

    def bound(err: FloatArray, lam: float, mu: float) -> FloatArray:
        v0 = 0.5 * np.sum(err * err, axis=1)
        return np.asarray(v0 ** (1.0 - mu) / (lam * 2.0**mu * (1.0 - mu)), dtype=float)

    for k in range(int(math.ceil(t_max / dt)) + 1):
        t = k * dt
        est_cam = np.einsum("nji,nj->ni", rot, es - pos)
        fruit_cam = np.einsum("nji,nj->ni", rot, fr - pos)
        m = est_cam / np.linalg.norm(est_cam, axis=1, keepdims=True)
        s_ = np.hypot(m[:, 0], m[:, 1])
        theta = np.arctan2(s_, m[:, 2])
        scale = np.where(s_ > 1e-12, theta / np.maximum(s_, 1e-300), 0.0)
        e_w = np.stack([m[:, 1] * scale, -m[:, 0] * scale, np.zeros(n)], axis=1)
        rot_now = phase == 0
        first = rot_now & np.isnan(bound_rot)
        bound_rot[first] = bound(e_w[first], g.lam_w, mu1)
        switch = rot_now & (np.linalg.norm(e_w, axis=1) <= rot_tol)
        phase[switch], t_rot[switch] = 1, t
        trans = phase == 1
        arrived = trans & (fruit_cam[:, 2] <= stop_depth_mm)
        t_stop[arrived] = t - t_rot[arrived]
        phase[arrived] = 2
        trans &= ~arrived
        if not np.any(phase < 2):
            break
        twist = np.zeros((n, 6))
        rot_now = phase == 0
        twist[rot_now, 3:] = -g.lam_w * np.sign(e_w[rot_now]) * np.abs(e_w[rot_now]) ** g.alpha1
        if np.any(trans):
            p_true = f * fruit_cam[trans, :2] / fruit_cam[trans, 2:3] + c
            e1 = p_true + rng.normal(0.0, noise_px, p_true.shape) - c
            z_hat = est_cam[trans, 2]
            e2 = z_hat - g.depth_offset
            firsttr = np.isnan(bound_tr[trans])
            idx = np.flatnonzero(trans)[firsttr]
            bound_tr[idx] = np.maximum(
                bound(e1[firsttr], g.lam_xy, mu3), bound(e2[firsttr, None], g.lam_z, mu2)
            )
            v_cz = g.lam_z * np.sign(e2) * np.abs(e2) ** g.alpha2
            z_jac = z_hat + g.depth_margin
            sig3 = np.sign(e1) * np.abs(e1) ** g.alpha3
            twist[trans, :2] = (z_jac[:, None] * g.lam_xy * sig3 + e1 * v_cz[:, None]) / f
            twist[trans, 2] = v_cz
            err_true = np.linalg.norm(p_true - c, axis=1)
            ti = np.flatnonzero(trans)
            ok = err_true <= settle_px
            newly = ok & np.isnan(settled[ti])
            settled[ti[newly]] = t - t_rot[ti[newly]]
            settled[ti[~ok]] = np.nan
        pos = pos + np.einsum("nij,nj->ni", rot, twist[:, :3]) * dt
        rot = np.einsum("nij,njk->nik", rot, _rodrigues_batch(twist[:, 3:] * dt))
    return BatchOutcome(
        t_rotation=t_rot,
        t_xy_settle=np.where(np.isnan(settled), np.inf, settled),
        t_stop=t_stop,
        bound_rotation=bound_rot,
        bound_translation=bound_tr,
    )


def _rodrigues_batch(w_dt: FloatArray) -> FloatArray:
    th = np.linalg.norm(w_dt, axis=1)
    safe = np.where(th > 1e-12, th, 1.0)
    k = w_dt / safe[:, None]
    kx = np.zeros((len(w_dt), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2], kx[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    kx[:, 1, 0], kx[:, 2, 0], kx[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c1 = np.sin(th)[:, None, None], (1.0 - np.cos(th))[:, None, None]
    out = np.eye(3)[None] + s * kx + c1 * (kx @ kx)
    out[th <= 1e-12] = np.eye(3)
    return np.asarray(out, dtype=float)


def random_cases(rng: np.random.Generator, n_runs: int) -> tuple[FloatArray, FloatArray]:
    cases = [random_case(rng) for _ in range(n_runs)]
    return np.array([c[0] for c in cases]), np.array([c[1] for c in cases])


def bound_monte_carlo(n_runs: int, seed: int, dt: float = 2e-3) -> BatchOutcome:
    """`n_runs` seeded TSMC runs (1 px noise) at random fruit/estimate pairs around the paper's case."""
    rng = np.random.default_rng(seed)
    fruits, ests = random_cases(rng, n_runs)
    return simulate_tsmc_batch(MehtaTsmcGains.paper(), fruits, ests, rng, noise_px=1.0, dt=dt)
