"""`scripts/bench.sh servo [--seed N] [--json]`: the three servo laws on identical seeded trials.

In-process against the PyBullet world (picker_world.World), driving the same pure code the arm_servo node
runs (picker_core.servo.loop.ServoLoop, features from picker_core.segmentation via servo.features):
  global estimate  the stereo pair (picker_core.stereo, pixels only) from an earlier stop ~1.2 m from the
                   fruit along the aisle, carried to the pick stop by the (exact) odometry;
  pre-position     joint position targets to the IK pose with the estimate at 10 cm on the approach axis;
  servo            hand camera 320x240 at 30 Hz -> features -> law -> joint velocities, until the beam;
  score            simulator truth at the beam contact (evaluation only): the distance of the fruit centre
                   from the approach axis (error_mm), palm-to-surface distance minus 1 cm (stop_error_mm),
                   success = contact with the fruit still on its stem.
Protocols: 21 trials at random reachable pick-box positions (Mehta Table 1), the same 21 for every law;
15 repeats from one start to one fruit (Mehta §7.3), varied by seeded camera noise, 95 % ellipse axes of the
contact point. Pixel noise (Gaussian, --pixel-noise DN) is added to every rendered image.
Also runs the papers' numerical reproduction bound check (100 seeded TSMC runs).

JSON: {"controllers": {"shi_p": {...}, "mehta_exp": {...}, "mehta_tsmc": {...}}, "paper": {...}}, each
controller with median_error_mm, max_error_mm, stop_error_mm (median), success_rate, mean_time_s,
ellipse_95_mm, and for mehta_tsmc within_bound_rate.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from picker_core.camera import StereoCamera
from picker_core.kinematics import ArmGeometry, UnreachableError, forward
from picker_core.segmentation import RIPE, SegmentationParams
from picker_core.servo.features import HandFeatureParams, expected_radius_px, hand_features
from picker_core.servo.laws import CONTROLLERS, gains_with, make_controller, parse_gain_overrides
from picker_core.servo.loop import TERMINAL, LoopParams, Phase, ServoLoop
from picker_core.servo.paper_sim import bound_monte_carlo
from picker_core.servo.pick import PickParams, home_configuration, plan_for_target, side_of
from picker_core.servo.types import ServoError
from picker_core.stereo import StereoMatchParams, StereoRipenessRanger

from picker_eval.bench.common import BenchError, parser, run
from picker_eval.bench.perception_scenes import world_module

CONTROL_HZ = 30.0
FRUIT_DIAMETER = 0.07
STEREO_BACKUP_M = 1.2  # distance stereo camera -> fruit at the global-view stop (m)
STEREO_AHEAD_OF_BASE_M = 0.20  # stereo pair ahead of the waist axis (robot.yaml stereo offset)
# Stereo heights (m) at which the fixed camera's body (robot.yaml fixed_camera, 7 cm ahead of the stereo
# pair on its mast) fills the stereo view.
STEREO_BLOCKED_Z = (0.83, 1.01)
MAX_PREPOSITION_S = 5.0
MAX_SERVO_S = 12.0


@dataclass(frozen=True)
class TrialResult:
    controller: str
    outcome: str  # contact | lost | timeout | no_estimate | unreachable
    success: bool
    error_mm: float
    stop_error_mm: float
    time_s: float
    contact_point_mm: tuple[float, float, float]  # palm centre at contact, base_link (mm)
    estimate_error_mm: float
    within_bound: bool | None
    bound_s: float


def _noisy(rgb: NDArray[np.uint8], rng: np.random.Generator, sigma: float) -> NDArray[np.uint8]:
    if sigma <= 0:
        return rgb
    return np.clip(
        rgb.astype(np.float32) + rng.normal(0.0, sigma, rgb.shape).astype(np.float32), 0, 255
    ).astype(np.uint8)


class Bench:
    def __init__(self, seed: int, pixel_noise: float, estimate_jitter_m: float = 0.0,
                 gain_overrides: dict[str, dict[str, float]] | None = None) -> None:
        wm = world_module()
        # depth_sweep: one attached fruit without a stem prop (lab_box's stems stay where the fruit was hung).
        self.world = wm.World("depth_sweep", seed)
        self.fruit_id = self.world.fruits()[0].id
        self.geom = ArmGeometry.from_yaml(self.world.config_dir / "robot.yaml")
        self.hand = self.world.camera("hand_camera")
        left, right = self.world.camera("stereo_left"), self.world.camera("stereo_right")
        self.ranger = StereoRipenessRanger(
            StereoCamera(left, right), SegmentationParams(), StereoMatchParams()
        )
        self.pick = PickParams()
        self.pixel_noise = pixel_noise
        self.estimate_jitter_m = estimate_jitter_m
        self.gain_overrides = gain_overrides or {}  # controller -> {gain: value}
        self.substeps = max(1, round(1.0 / (CONTROL_HZ * self.world.time_step)))
        self.dt = self.substeps * self.world.time_step

    # ------------------------------------------------------------------------------------ set-up

    def sample_positions(self, rng: np.random.Generator, n: int) -> list[NDArray[np.float64]]:
        """Random fruit centres in the pick box (Shi eq. 7, both sides), reachable per the IK."""
        out: list[NDArray[np.float64]] = []
        for _ in range(50 * n):
            if len(out) == n:
                break
            side = 1.0 if rng.random() < 0.5 else -1.0
            p = np.array([rng.uniform(-0.2, 0.2), side * rng.uniform(0.3, 0.5), rng.uniform(0.55, 1.45)])
            try:
                plan_for_target(self.geom, p, FRUIT_DIAMETER, self.pick)
            except UnreachableError:
                continue
            out.append(p)
        if len(out) < n:
            raise BenchError(f"only {len(out)} of {n} reachable pick-box positions found")
        return out

    def global_estimate(
        self, fruit: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64] | None:
        """Stereo estimate (pixels only) from an earlier stop STEREO_BACKUP_M away along the aisle, carried to
        the pick stop's base_link by the (exact) odometry. Truth only frames the shot, as the planner's
        scan would: the chassis (on the aisle centre line) yaws towards the fruit and the lift puts the
        stereo camera about at the fruit's height, avoiding the band where the fixed-camera mast's camera
        body sits right in front of the stereo pair (STEREO_BLOCKED_Z)."""
        w = self.world
        cam_z0 = self.geom.arm_base_z(0.0)  # stereo camera height at lift 0 (level with the arm base)
        cam_z = float(fruit[2] + rng.uniform(-0.08, 0.08))
        lo, hi = STEREO_BLOCKED_Z
        if lo < cam_z < hi:
            cam_z = lo if cam_z - lo < hi - cam_z else hi
        lift = float(np.clip(cam_z - cam_z0, 0.0, 1.2))
        reach = STEREO_BACKUP_M + STEREO_AHEAD_OF_BASE_M
        yaw = math.asin(float(np.clip(fruit[1] / reach, -0.9, 0.9)))
        w.teleport_base(float(fruit[0] - reach * math.cos(yaw)), 0.0, yaw)
        w.reset_joint_positions(home_configuration(self.geom, side_of(self.geom, fruit), lift, self.pick))
        w.step(2)
        left = _noisy(w.render("stereo_left").rgb, rng, self.pixel_noise)
        right = _noisy(w.render("stereo_right").rgb, rng, self.pixel_noise)
        map_T_left = w.link_transform("stereo_left_optical_frame")
        res = self.ranger.process(left, right, map_T_left)
        w.teleport_base(0.0, 0.0, 0.0)
        cands = [f for f in res.fruits if f.stage == RIPE and f.position_base is not None]
        if not cands:
            return None
        # The planner's choice: the ripe fruit nearest the pick-box centre on that side (base_link = map).
        box_c = np.array([0.0, 0.4 * side_of(self.geom, fruit), fruit[2]])
        best = min(cands, key=lambda f: float(np.linalg.norm(np.asarray(f.position_base)[:2] - box_c[:2])))
        return np.asarray(best.position_base, dtype=float)

    # ------------------------------------------------------------------------------------ one trial

    def trial(
        self, controller: str, fruit: NDArray[np.float64], seed: int, start_q: NDArray[np.float64] | None
    ) -> TrialResult:
        w = self.world
        rng = np.random.default_rng(seed)
        w.reset()
        w.move_fruit(self.fruit_id, fruit)
        est = self.global_estimate(fruit, rng)
        nan3 = (math.nan, math.nan, math.nan)
        if est is None:
            return TrialResult(
                controller, "no_estimate", False, math.nan, math.nan, math.nan, nan3, math.nan, None, math.nan
            )
        if self.estimate_jitter_m > 0:  # optional stress test: a worse global estimate than the stereo's
            est = est + rng.normal(0.0, self.estimate_jitter_m, 3)
        est_err = float(np.linalg.norm(est - fruit) * 1000)
        try:
            plan = plan_for_target(self.geom, est, FRUIT_DIAMETER, self.pick)
        except UnreachableError:
            return TrialResult(
                controller, "unreachable", False, math.nan, math.nan, math.nan, nan3, est_err, None, math.nan
            )
        q0 = (
            start_q
            if start_q is not None
            else home_configuration(self.geom, side_of(self.geom, est), plan.lift, self.pick)
        )
        w.reset_joint_positions(q0)
        q_pre = np.asarray(plan.solutions[0].q)
        w.command_joint_positions(q_pre)
        for _ in range(int(MAX_PREPOSITION_S / self.dt)):
            w.step(self.substeps)
            if float(np.max(np.abs(w.joint_positions() - q_pre))) < 2e-3:
                break
        law = make_controller(controller, self.hand, gains_with(controller, self.gain_overrides.get(controller)))
        loop = ServoLoop(self.geom, self.hand, law, est, LoopParams(servo_timeout_s=MAX_SERVO_S))
        t0 = w.time_s
        loop.start(t0)
        fparams = HandFeatureParams()
        anchor = loop.predicted_uv(w.joint_positions())
        radius = expected_radius_px(self.hand, loop.estimate_cam(w.joint_positions()), FRUIT_DIAMETER)
        blocked = False
        settle_t: float | None = None
        step = None
        for _ in range(int((MAX_SERVO_S + 1.0) / self.dt)):
            q = w.joint_positions()
            t = w.time_s
            rgb = _noisy(w.render("hand_camera").rgb, rng, self.pixel_noise)
            ho = hand_features(rgb, self.hand, fparams, anchor, FRUIT_DIAMETER, t, radius)
            # Track the blob; once lost, look again where the estimate projects (as the node does).
            if ho.features is not None:
                anchor, radius = (ho.features.u, ho.features.v), ho.radius_px
            else:
                anchor = loop.predicted_uv(q)
                radius = expected_radius_px(self.hand, loop.estimate_cam(q), FRUIT_DIAMETER)
            step = loop.step(
                t, q, self.dt, ho.features, t, blocked or w.photoelectric_blocked(), ho.fills_view
            )
            if (
                step.command is not None
                and loop.phase == Phase.SERVO
                and math.isfinite(step.command.pixel_error)
            ):
                # Image error settled: from the first step after which it stays within 3 px.
                if step.command.pixel_error > 3.0:
                    settle_t = None
                elif settle_t is None:
                    settle_t = t - loop.t_translation_start
            if step.phase in TERMINAL:
                break
            w.command_joint_velocities(step.joint_velocity)
            for _ in range(self.substeps):
                w.step(1)
                if w.photoelectric_blocked():  # the beam callback stops the arm at once (as the node does)
                    w.hold_arm()
                    blocked = True
                    break
        assert step is not None
        w.hold_arm()
        w.step(self.substeps)
        truth = next(f for f in w.fruits() if f.id == self.fruit_id)
        tool = w.link_transform("tool_link")
        axis, palm = tool[:3, 0], tool[:3, 3]
        d = np.asarray(truth.position) - palm
        along = float(d @ axis)
        off = float(np.linalg.norm(d - along * axis))
        radius = 0.5 * truth.diameter_m
        surface = along - math.sqrt(max(radius * radius - off * off, 0.0))
        stop_err = (surface - self.pick.beam_distance_m) * 1000
        moved = float(np.linalg.norm(np.asarray(truth.position) - fruit))
        contact = step.phase == Phase.CONTACT
        success = contact and truth.state == 1 and truth.on_plant and moved < 0.02
        within: bool | None = None
        bound = math.nan
        if controller == "mehta_tsmc" and contact:
            t_contact = w.time_s - loop.t_translation_start
            t_rot = loop.t_translation_start - t0
            bound = loop.translation_bound
            rot_ok = (not math.isfinite(loop.rotation_bound)) or t_rot <= loop.rotation_bound + self.dt
            settle = max(t_contact, settle_t if settle_t is not None else t_contact)
            within = bool(rot_ok and math.isfinite(bound) and settle <= bound)
        pm = forward(self.geom, w.joint_positions())[:3, 3] * 1000
        palm_mm = (float(pm[0]), float(pm[1]), float(pm[2]))
        return TrialResult(
            controller,
            step.phase.value,
            bool(success),
            off * 1000,
            stop_err,
            w.time_s - t0,
            palm_mm,
            est_err,
            within,
            bound,
        )


def ellipse_axes_95(points_mm: NDArray[np.float64]) -> dict[str, list[float]]:
    """Full axes (mm) of the 95 % confidence ellipses of the points projected on the xy, yz, xz planes."""
    chi2_95_2dof = 5.991
    out: dict[str, list[float]] = {}
    for name, (i, j) in {"xy": (0, 1), "yz": (1, 2), "xz": (0, 2)}.items():
        if len(points_mm) < 3:
            out[name] = [math.nan, math.nan]
            continue
        cov = np.cov(points_mm[:, [i, j]].T)
        ev = np.sort(np.clip(np.linalg.eigvalsh(cov), 0.0, None))[::-1]
        out[name] = [float(2 * math.sqrt(chi2_95_2dof * e)) for e in ev]
    return out


def summarize(trials: list[TrialResult], repeats: list[TrialResult]) -> dict[str, Any]:
    ok = [t for t in trials if t.outcome == "contact"]
    errs = np.array([t.error_mm for t in ok]) if ok else np.array([math.nan])
    out: dict[str, Any] = {
        "n_trials": len(trials),
        "median_error_mm": float(np.median(errs)),
        "max_error_mm": float(np.max(errs)),
        "stop_error_mm": float(np.median([t.stop_error_mm for t in ok])) if ok else math.nan,
        "stop_error_max_abs_mm": float(np.max(np.abs([t.stop_error_mm for t in ok]))) if ok else math.nan,
        "success_rate": float(np.mean([t.success for t in trials])),
        "mean_time_s": float(np.mean([t.time_s for t in ok])) if ok else math.nan,
        "outcomes": {o: sum(t.outcome == o for t in trials) for o in sorted({t.outcome for t in trials})},
        "estimate_error_mm_median": float(np.nanmedian([t.estimate_error_mm for t in trials])),
    }
    rep_ok = [t for t in repeats if t.outcome == "contact"]
    pts = np.array([t.contact_point_mm for t in rep_ok]) if rep_ok else np.zeros((0, 3))
    out["repeats"] = {
        "n": len(repeats),
        "success_rate": float(np.mean([t.success for t in repeats])) if repeats else math.nan,
        "median_error_mm": float(np.median([t.error_mm for t in rep_ok])) if rep_ok else math.nan,
        "ellipse_95_mm": ellipse_axes_95(pts),
    }
    out["ellipse_95_mm"] = out["repeats"]["ellipse_95_mm"]
    bounds = [t.within_bound for t in trials if t.within_bound is not None]
    if trials and trials[0].controller == "mehta_tsmc":
        out["within_bound_rate"] = float(np.mean(bounds)) if bounds else math.nan
        out["bound_s_median"] = float(np.nanmedian([t.bound_s for t in trials]))
    return out


def _plot(results: dict[str, list[TrialResult]], out: Path) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for name, trials in results.items():
        errs = sorted(t.error_mm for t in trials if t.outcome == "contact")
        axes[0].plot(errs, np.linspace(0, 1, len(errs)), marker=".", label=name)
        axes[1].scatter(
            [t.time_s for t in trials if t.outcome == "contact"],
            [t.error_mm for t in trials if t.outcome == "contact"],
            label=name,
            s=12,
        )
    axes[0].set_xlabel("centring error at contact (mm)")
    axes[0].set_ylabel("fraction of trials")
    axes[1].set_xlabel("servo time to contact (s)")
    axes[1].set_ylabel("centring error (mm)")
    for a in axes:
        a.grid(True, alpha=0.3)
        a.legend()
    fig.tight_layout()
    fig.savefig(out / "servo_errors.png", dpi=110)
    plt.close(fig)


def body(args: argparse.Namespace) -> dict[str, Any]:
    names = CONTROLLERS if args.controllers == "all" else tuple(args.controllers.split(","))
    for n in names:
        if n not in CONTROLLERS:
            raise BenchError(f"unknown controller {n!r} (known: {', '.join(CONTROLLERS)})")
    overrides: dict[str, dict[str, float]] = {}
    for spec in args.gains:
        law, sep, text = spec.partition(":")
        if not sep or law not in CONTROLLERS:
            raise BenchError(f"--gains {spec!r}: expected LAW:NAME=V with LAW one of {', '.join(CONTROLLERS)}")
        try:
            overrides[law] = {**overrides.get(law, {}), **parse_gain_overrides(text)}
            gains_with(law, overrides[law])
        except ServoError as exc:
            raise BenchError(f"--gains {spec!r}: {exc}") from None
    bench = Bench(args.seed, args.pixel_noise, args.estimate_jitter_mm / 1000.0, overrides)
    rng = np.random.default_rng(args.seed)
    positions = bench.sample_positions(rng, args.trials)
    repeat_fruit = positions[0]
    repeat_start = home_configuration(bench.geom, side_of(bench.geom, repeat_fruit), 0.5, bench.pick)
    per: dict[str, list[TrialResult]] = {}
    out: dict[str, Any] = {"controllers": {}}
    for name in names:
        trials = [bench.trial(name, p, args.seed * 1000 + i, None) for i, p in enumerate(positions)]
        repeats = [
            bench.trial(name, repeat_fruit, args.seed * 1000 + 500 + k, repeat_start)
            for k in range(args.repeats)
        ]
        per[name] = trials
        out["controllers"][name] = summarize(trials, repeats)
        out["controllers"][name]["trials"] = [t.__dict__ for t in trials]
        print(
            f"bench servo: {name}: {out['controllers'][name]['median_error_mm']:.2f} mm median, "
            f"success {out['controllers'][name]['success_rate']:.2f}",
            file=sys.stderr,
        )
    if args.paper_runs > 0:
        runs = bound_monte_carlo(args.paper_runs, args.seed)
        out["paper"] = {
            "tsmc_runs": int(len(runs.t_stop)),
            "within_bound_rate": float(np.mean(runs.within_bound)),
            "reached_rate": float(np.mean(runs.reached)),
        }
    _plot(per, args.out)
    out["protocol"] = {
        "trials": args.trials,
        "repeats": args.repeats,
        "pixel_noise_dn": args.pixel_noise,
        "control_hz": CONTROL_HZ,
        "estimate_jitter_mm": args.estimate_jitter_mm,
        "renderer": bench.world.renderer_name,
    }
    bench.world.close()
    return out


def main(argv: list[str] | None = None) -> int:
    p = parser("servo", __doc__.splitlines()[0] if __doc__ else "servo benchmark")
    p.add_argument(
        "--trials", type=int, default=21, help="random pick-box trials per controller (default 21)"
    )
    p.add_argument("--repeats", type=int, default=15, help="repeats from one start to one fruit (default 15)")
    p.add_argument(
        "--controllers", default="all", help="comma-separated subset of shi_p,mehta_exp,mehta_tsmc"
    )
    p.add_argument("--pixel-noise", type=float, default=2.0, help="Gaussian image noise (DN, default 2)")
    p.add_argument(
        "--estimate-jitter-mm",
        type=float,
        default=0.0,
        help="stress test: Gaussian error (mm per axis) added to the stereo estimate (default 0)",
    )
    p.add_argument("--paper-runs", type=int, default=100, help="numerical TSMC bound runs (default 100)")
    p.add_argument(
        "--gains",
        action="append",
        default=[],
        metavar="LAW:NAME=V[,NAME=V]",
        help="gain overrides of one law, e.g. shi_p:k_shoulder=0.6 (repeatable; as arm_servo's 'gains')",
    )
    return run("servo", body, p, argv)


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["Bench", "TrialResult", "ellipse_axes_95", "main", "summarize"]
