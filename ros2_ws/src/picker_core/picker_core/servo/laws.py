"""The three servo laws behind one interface (pure, no rclpy), chosen by name with `make_controller`.

- `shi_p` (Shi et al. 2020 §3.4): decoupled proportional laws in joint space, no depth: waist <- lateral
  image deviation, elbow <- longitudinal deviation, shoulder <- apparent-size (area) deviation.
- `mehta_exp` (Mehta & Burks 2014): rotation PD on e_w = u*theta (eq. 13-17), then the hybrid translation
  law (eq. 18-27): image-plane velocity from pixels, optical-axis velocity from the depth estimate.
- `mehta_tsmc` (Mehta et al. 2019): terminal sliding-mode rotation (eq. 11), depth (eq. 24) and image
  (eq. 27) laws with exponents alpha_i in (0, 1), and the settling-time bound (eq. 17, 32, 35).

Every law maps an observation to a `ServoCommand` (camera body twist, or joint velocities for `shi_p`);
`picker_core.servo.mapping` turns twists into joint velocities. Signs are derived in
picker_core.image_jacobian and picker_core.servo.rotation (the papers' signs disagree), with e_v1 = p - p_d.
Length units: whatever the observation uses (m for the robot, mm in the paper reproduction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from picker_core.camera import PinholeCamera
from picker_core.params import ParameterError, param
from picker_core.servo.bounds import settling_time_bound, sig
from picker_core.servo.rotation import l_omega
from picker_core.servo.types import ServoCommand, ServoError, ServoObservation

FloatArray = NDArray[np.float64]

CONTROLLERS: tuple[str, ...] = ("shi_p", "mehta_exp", "mehta_tsmc")


class ServoController(Protocol):
    """A visual-servo law. `rotation_step` points the optical axis at the global estimate (the rotation
    stage, not used by `shi_p`); `translation_step` drives the hand-camera features to the image centre
    while approaching. `reset` forgets internal state (none of the laws keeps any today)."""

    name: str
    uses_rotation_stage: bool
    needs_estimate_depth: bool  # the translation law needs the global estimate's depth z_hat > 0

    def reset(self) -> None: ...

    def rotation_step(self, e_omega: FloatArray, dt: float) -> ServoCommand: ...

    def translation_step(self, obs: ServoObservation, dt: float) -> ServoCommand: ...

    def rotation_bound(self, e_omega: FloatArray) -> float: ...


def _desired_pixel(camera: PinholeCamera) -> FloatArray:
    return np.array([camera.cx, camera.cy])


def _require_features(obs: ServoObservation) -> tuple[float, float, float]:
    f = obs.features
    if f is None or not f.finite:
        raise ServoError("translation_step needs finite hand-camera features (the loop filters NaN/missing)")
    return f.u, f.v, f.area


def _require_depth(obs: ServoObservation) -> float:
    if obs.estimate_cam is None or not np.all(np.isfinite(obs.estimate_cam)):
        raise ServoError("this law needs the global estimate in the camera frame (eq. 12) for its depth")
    return float(obs.estimate_cam[2])


# --------------------------------------------------------------------------------------------- shi_p


@dataclass(frozen=True)
class ShiGains:
    """Joint-space P gains (rad/s per unit error). Errors: lateral and longitudinal deviations as bearing
    angles (px / f, rad), size deviation e_a = 1 - sqrt(area / desired_area) (dimensionless)."""

    k_waist: float = 0.8
    k_elbow: float = 1.0
    k_shoulder: float = 0.35
    # Desired blob area as a multiple of the image area: > 1 keeps e_a > 0 until the beam stops the arm.
    desired_area_ratio: float = 1.5


class ShiP:
    """Shi §3.4: waist <- lateral, elbow <- longitudinal, shoulder <- area; no depth."""

    name = "shi_p"
    uses_rotation_stage = False
    needs_estimate_depth = False

    def __init__(self, camera: PinholeCamera, gains: ShiGains | None = None) -> None:
        self.camera = camera
        self.gains = gains or ShiGains()
        if self.gains.desired_area_ratio <= 0:
            raise ServoError(f"shi_p desired_area_ratio must be > 0, got {self.gains.desired_area_ratio}")

    def reset(self) -> None:
        return None

    def rotation_step(self, e_omega: FloatArray, dt: float) -> ServoCommand:
        raise ServoError("shi_p has no rotation stage (pre-positioning alone brings the fruit into view)")

    def rotation_bound(self, e_omega: FloatArray) -> float:
        return math.nan

    def translation_step(self, obs: ServoObservation, dt: float) -> ServoCommand:
        u, v, area = _require_features(obs)
        g, cam = self.gains, self.camera
        lateral = math.atan2(u - cam.cx, cam.fx)  # > 0: fruit right of the image centre
        longitudinal = math.atan2(v - cam.cy, cam.fy)  # > 0: fruit below the centre
        desired_area = g.desired_area_ratio * cam.width * cam.height
        e_area = 1.0 - math.sqrt(max(area, 0.0) / desired_area)  # > 0: fruit still too small (far)
        qd = np.zeros(5)
        # Waist: the camera's x axis is the (horizontal) joint axis, so turning the waist by -d yaws the
        # camera to the right whatever the side. Elbow: raising it pitches the camera up. Shoulder: leaning
        # forward (theta2 decreasing) brings the palm towards the fruit.
        qd[1] = -g.k_waist * lateral
        qd[3] = -g.k_elbow * longitudinal
        qd[2] = -g.k_shoulder * e_area
        depth = float(obs.estimate_cam[2]) if obs.estimate_cam is not None else math.nan
        return ServoCommand(
            camera_twist=None,
            joint_velocity=qd,
            e_v=np.array([u - cam.cx, v - cam.cy, e_area]),
            pixel_error=float(math.hypot(u - cam.cx, v - cam.cy)),
            depth_estimate=depth,
        )


# --------------------------------------------------------------------------------------------- mehta_exp


@dataclass(frozen=True)
class MehtaExpGains:
    """Mehta & Burks 2014 eq. 14-27. Defaults are for the robot in SI units (m, px); `paper()` gives eq. 57
    (mm). k_dw's value is lost in the paper's text (eq. 57 lists "k_dw," then k_dv1 = 0.1): 0.1 is assumed.
    z_d (eq. 19) < 0 asks for a depth behind the estimated centre, so alpha*z_hat >= z holds with margin
    and the beam, not the law, ends the approach (the paper relies on the proximity sensor the same way)."""

    k_pw: float = 8.0
    k_dw: float = 0.1
    k_pv1: float = 0.0012  # (m/s)/px
    k_dv1: float = 1.0e-4  # k'_dv1 (m)
    k_pv2: float = 1.0
    k_dv2: float = 0.4
    alpha: float = 1.0
    z_d: float = -0.03  # m

    @classmethod
    def paper(cls) -> MehtaExpGains:
        """Eq. 57 in millimetres; alpha and z_d are not given in the paper (our choice, see paper_sim)."""
        return cls(k_pw=8.0, k_dw=0.1, k_pv1=10.0, k_dv1=0.1, k_pv2=1.0, k_dv2=0.4, alpha=1.2, z_d=100.0)


class MehtaExp:
    name = "mehta_exp"
    uses_rotation_stage = True
    needs_estimate_depth = True

    def __init__(self, camera: PinholeCamera, gains: MehtaExpGains | None = None) -> None:
        self.camera = camera
        self.gains = gains or MehtaExpGains()
        g = self.gains
        if min(g.k_pw, g.k_pv1, g.k_pv2, g.alpha) <= 0 or min(g.k_dw, g.k_dv1, g.k_dv2) < 0:
            raise ServoError(f"mehta_exp gains must be positive (derivative gains >= 0): {g}")

    def reset(self) -> None:
        return None

    def rotation_step(self, e_omega: FloatArray, dt: float) -> ServoCommand:
        """Eq. 17 in the camera frame: w_c = -k_pw (I + k_dw L_w)^-1 e_w (de_w = L_w w_c, eq. 15)."""
        g = self.gains
        e = np.asarray(e_omega, dtype=float).reshape(3)
        w = -g.k_pw * np.linalg.solve(np.eye(3) + g.k_dw * l_omega(e), e)
        return ServoCommand(camera_twist=np.concatenate([np.zeros(3), w]), joint_velocity=None, e_omega=e)

    def rotation_bound(self, e_omega: FloatArray) -> float:
        return math.nan

    def translation_step(self, obs: ServoObservation, dt: float) -> ServoCommand:
        u, v, _ = _require_features(obs)
        z_hat = _require_depth(obs)
        if z_hat <= 0:
            raise ServoError(f"depth estimate must be > 0, got {z_hat}")
        g, cam = self.gains, self.camera
        p = np.array([u, v])
        e_v1 = _desired_pixel(cam) - p  # eq. 18
        e_v2 = g.z_d - g.alpha * z_hat  # eq. 19
        v_cz = -g.k_pv2 / (1.0 + g.alpha * g.k_dv2) * e_v2  # eq. 21
        j1 = np.diag([cam.fx, cam.fy])  # J'_v (eq. 24)
        j2 = p - _desired_pixel(cam)  # J''_v = (u - u0, v - v0)
        k = g.k_dv1 / z_hat
        v_c1 = np.linalg.solve(np.eye(2) + k * j1, -g.k_pv1 * e_v1 + k * j2 * v_cz)  # eq. 27
        twist = np.array([v_c1[0], v_c1[1], v_cz, 0.0, 0.0, 0.0])
        return ServoCommand(
            camera_twist=twist,
            joint_velocity=None,
            e_v=np.array([-e_v1[0], -e_v1[1], e_v2]),
            pixel_error=float(np.linalg.norm(e_v1)),
            depth_estimate=z_hat,
        )


# --------------------------------------------------------------------------------------------- mehta_tsmc


@dataclass(frozen=True)
class MehtaTsmcGains:
    """Mehta et al. 2019 eq. 11, 24, 27 (the paper gives no numbers; these are ours, SI units, px).

    depth_offset: e_v2 = z_hat - depth_offset (eq. 22 uses depth_offset = 0: the fruit centre; < 0 aims
    behind it so the beam always ends the approach). depth_margin is added to z_hat in the image law so that
    the depth ratio xi = z_hat/z >= 1 (Remark 2) despite the global estimate's error."""

    lam_w: float = 3.0
    alpha1: float = 0.5
    # 1.0: the approach from a 13 cm standoff in ~0.5 s; the loop's braking profile
    # (LoopTimeouts.approach_decel_mps2) slows it to the blind speed before the beam.
    lam_z: float = 1.0
    alpha2: float = 0.5
    lam_xy: float = 10.0
    alpha3: float = 0.5
    depth_offset: float = -0.03
    depth_margin: float = 0.03

    @classmethod
    def paper(cls) -> MehtaTsmcGains:
        """Millimetre gains for the paper reproduction (fruit reached in about 2 s, as in §5)."""
        return cls(
            lam_w=4.0,
            alpha1=0.5,
            lam_z=32.0,
            alpha2=0.5,
            lam_xy=20.0,
            alpha3=0.5,
            depth_offset=0.0,
            depth_margin=0.0,
        )


class MehtaTsmc:
    name = "mehta_tsmc"
    uses_rotation_stage = True
    needs_estimate_depth = True

    def __init__(self, camera: PinholeCamera, gains: MehtaTsmcGains | None = None) -> None:
        self.camera = camera
        self.gains = gains or MehtaTsmcGains()
        g = self.gains
        for a in (g.alpha1, g.alpha2, g.alpha3):
            if not 0.0 < a < 1.0:
                raise ServoError(f"mehta_tsmc exponents must be in (0, 1), got {a}")
        if min(g.lam_w, g.lam_z, g.lam_xy) <= 0 or g.depth_margin < 0:
            raise ServoError(f"mehta_tsmc gains must be > 0 (depth_margin >= 0): {g}")

    def reset(self) -> None:
        return None

    def rotation_step(self, e_omega: FloatArray, dt: float) -> ServoCommand:
        """Eq. 11 with the derived sign: w_c = -Lambda_w sig(e_w)^alpha1."""
        g = self.gains
        e = np.asarray(e_omega, dtype=float).reshape(3)
        w = -g.lam_w * sig(e, g.alpha1)
        return ServoCommand(
            camera_twist=np.concatenate([np.zeros(3), w]),
            joint_velocity=None,
            e_omega=e,
            time_bound=self.rotation_bound(e),
        )

    def rotation_bound(self, e_omega: FloatArray) -> float:
        """Eq. 17 with mu1 = (alpha1 + 1)/2."""
        return settling_time_bound(e_omega, self.gains.lam_w, self.gains.alpha1)

    def errors(self, obs: ServoObservation) -> tuple[FloatArray, float, float]:
        """(e_v1 = p - p_d in px, e_v2 in length units, z_hat)."""
        u, v, _ = _require_features(obs)
        z_hat = _require_depth(obs)
        return np.array([u, v]) - _desired_pixel(self.camera), z_hat - self.gains.depth_offset, z_hat

    def translation_bound(self, e_v1: FloatArray, e_v2: float) -> tuple[float, float]:
        """(t'_xy, t'_z): eq. 35 and 32 with mu = (alpha + 1)/2 and xi = 1."""
        g = self.gains
        return (settling_time_bound(e_v1, g.lam_xy, g.alpha3), settling_time_bound([e_v2], g.lam_z, g.alpha2))

    def translation_step(self, obs: ServoObservation, dt: float) -> ServoCommand:
        g, cam = self.gains, self.camera
        e_v1, e_v2, z_hat = self.errors(obs)
        if z_hat <= 0:
            raise ServoError(f"depth estimate must be > 0, got {z_hat}")
        v_cz = g.lam_z * float(sig(e_v2, g.alpha2))  # eq. 24 (de_v2 = -xi v_cz)
        j2 = e_v1  # (u - u0, v - v0) = -J''_v of eq. 20, as p_d is the principal point
        z_jac = z_hat + g.depth_margin
        v_c1 = (z_jac * g.lam_xy * sig(e_v1, g.alpha3) + j2 * v_cz) / np.array([cam.fx, cam.fy])  # eq. 27
        t_xy, t_z = self.translation_bound(e_v1, e_v2)
        return ServoCommand(
            camera_twist=np.array([v_c1[0], v_c1[1], v_cz, 0.0, 0.0, 0.0]),
            joint_velocity=None,
            e_v=np.array([e_v1[0], e_v1[1], e_v2]),
            pixel_error=float(np.linalg.norm(e_v1)),
            depth_estimate=z_hat,
            time_bound=max(t_xy, t_z),
        )


# --------------------------------------------------------------------------------------------- factory

GAIN_TYPES: dict[str, type] = {"shi_p": ShiGains, "mehta_exp": MehtaExpGains, "mehta_tsmc": MehtaTsmcGains}


def parse_gain_overrides(text: str) -> dict[str, float]:
    """'name=value,name=value' -> {name: value}; a malformed entry raises ServoError naming it."""
    out: dict[str, float] = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, sep, value = item.partition("=")
        try:
            if not sep:
                raise ValueError("missing '='")
            out[name.strip()] = float(value)
        except ValueError as exc:
            raise ServoError(f"bad gain entry {item!r} ({exc})") from exc
    return out


def gains_with(name: str, overrides: dict[str, Any] | None = None) -> Any:
    """Default gains of controller `name` with `overrides` (unknown keys raise ServoError)."""
    if name not in GAIN_TYPES:
        raise ServoError(f"unknown controller {name!r} (known: {', '.join(CONTROLLERS)})")
    g = GAIN_TYPES[name]()
    if overrides:
        known = {f.name for f in fields(g)}
        bad = sorted(set(overrides) - known)
        if bad:
            raise ServoError(f"unknown {name} gain(s) {bad} (known: {sorted(known)})")
        g = replace(g, **{k: float(v) for k, v in overrides.items()})
    return g


def make_controller(name: str, camera: PinholeCamera, gains: Any = None) -> ServoController:
    """`shi_p`, `mehta_exp` or `mehta_tsmc` with the given (or default) gains."""
    if name == "shi_p":
        return ShiP(camera, gains)
    if name == "mehta_exp":
        return MehtaExp(camera, gains)
    if name == "mehta_tsmc":
        return MehtaTsmc(camera, gains)
    raise ServoError(f"unknown controller {name!r} (known: {', '.join(CONTROLLERS)})")


@dataclass(frozen=True)
class LawParams:
    """Which law runs and its gain overrides; the arm_servo node declares them as its parameters. The gain
    text is checked on construction (ParameterError naming `gains`)."""

    controller: str = field(default="mehta_tsmc", metadata=param("servo law", choices=CONTROLLERS))
    gains: str = field(default="", metadata=param("gain overrides of the law, 'name=value,name=value' (the next "
                                                  "pick takes a new value)", dynamic=True))

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ParameterError(f"parameter 'controller': {self.controller!r} is not one of {', '.join(CONTROLLERS)}")
        self.gain_set()

    def gain_set(self) -> Any:
        """The law's default gains with the overrides applied."""
        try:
            return gains_with(self.controller, parse_gain_overrides(self.gains))
        except ServoError as exc:
            raise ParameterError(f"parameter 'gains': {exc}") from exc

    def make(self, camera: PinholeCamera) -> ServoController:
        """A fresh controller for one pick (the camera model of that pick)."""
        return make_controller(self.controller, camera, self.gain_set())
