"""`scripts/bench.sh grasp [--seed N] [--json]`: the grasp-detach cycle at the 8 pick-box vertices.

In-process against the PyBullet world, Shi Table 4 protocol: one fruit at each of the 8 vertices of the
pick box (eq. 7, the right side, lab_box scenario), `--trials` approaches each (Shi: 50).
  approach   the servo benchmark's trial (picker_eval.bench.servo.Bench): global estimate from the
             stereo pair (pixels only), pre-position, hand-camera servo until the photoelectric beam;
  grasp      the gripper node's state machine (picker_core.gripper_fsm.GripperFsm) fed with the world's
             photoelectric switch and finger positions at `SENSOR_HZ`, armed at contact; it commands the
             fingers; HOLDING = fingers stopped on the fruit;
  detach     picker_core.servo.pick.detach_configuration (pull back + wrist bend), then
  store      store_configuration over the bin, gripper/release, fingers open.
Scored from simulator truth (evaluation only): success = the fruit ends IN_BIN; false close = the FSM
closed (CLOSING) but the world made no grasp (`fruit_grasped` event) during that close.
Leaf test: the world's leaves are visual only (no collision), so the photoelectric ray cannot see them; a
leaf crossing the beam is therefore synthesised as beam readings (seeded crossing durations, plus 1-2
reading flickers) fed to the FSM, while the world's real fingers close on nothing.

JSON: success_rate, false_closes, trials, per_vertex {vertex: {success_rate, mean_time_s, outcomes}},
mean_time_s, leaf {...}.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from picker_core.gripper_fsm import GripperFsm, GripperFsmConfig, GripperState, finger_closure
from picker_core.kinematics import KinematicsError
from picker_core.servo.pick import detach_configuration, side_of, store_configuration

from picker_eval.bench.common import BenchError, parser, run

SENSOR_HZ = 120.0  # photoelectric + finger readings (every 2nd physics step at 240 Hz)
GRASP_TIMEOUT_S = 3.0
MOVE_TIMEOUT_S = 6.0
SETTLE_S = 1.5
IN_BIN = 4


@dataclass(frozen=True)
class GraspTrial:
    vertex: int
    outcome: str  # in_bin | approach:<phase> | grasp_fault | detach_failed | store_failed | dropped | ...
    success: bool
    false_close: bool
    time_s: float  # servo start .. fruit released over the bin (sim s)
    servo_time_s: float
    fsm_detail: str


def _vertices() -> list[NDArray[np.float64]]:
    """Fruit centres (map = base_link at the origin) of the 8 lab_box vertices, from the scenario file."""
    from picker_core.resources import config_dir  # noqa: PLC0415
    from picker_core.robot_config import load_robot_config  # noqa: PLC0415
    from picker_world.scenarios import load_scenario  # noqa: PLC0415

    cfg_dir = config_dir()
    sc = load_scenario("lab_box", 0, cfg_dir, load_robot_config(cfg_dir),
                       overrides={"params": {"vertex": -1}})
    pts = [np.asarray(f.position, dtype=float) for f in sc.fruits]
    if len(pts) != 8:
        raise BenchError(f"lab_box with vertex -1 should hold 8 fruit, got {len(pts)}")
    return pts


class GraspBench:
    def __init__(self, seed: int, pixel_noise: float, controller: str) -> None:
        from picker_eval.bench.servo import Bench  # noqa: PLC0415 - the servo benchmark's approach

        self.approach = Bench(seed, pixel_noise)
        self.world = self.approach.world
        self.geom = self.approach.geom
        self.pick = self.approach.pick
        self.controller = controller
        self.fsm_config = GripperFsmConfig()
        self.travel = self.world.robot_config.gripper.finger_travel
        self.sensor_steps = max(1, round(1.0 / (SENSOR_HZ * self.world.time_step)))

    # ------------------------------------------------------------------ helpers
    def _fruit(self) -> Any:
        return next(f for f in self.world.fruits() if f.id == self.approach.fruit_id)

    def _closure(self) -> float:
        left, right = self.world.finger_positions()
        return finger_closure(float(left), float(right), self.travel)

    def _sense(self, fsm: GripperFsm) -> list[str]:
        """One sensor period: step physics, feed the FSM, command the fingers. Returns transition kinds."""
        w = self.world
        w.step(self.sensor_steps)
        t = w.time_s
        kinds = [tr.kind for tr in fsm.on_beam(t, w.photoelectric_blocked())]
        kinds += [tr.kind for tr in fsm.on_fingers(t, self._closure())]
        kinds += [tr.kind for tr in fsm.tick(t)]
        w.command_gripper(fsm.command_closure)
        return kinds

    def _move(self, fsm: GripperFsm, q: NDArray[np.float64]) -> bool:
        w = self.world
        w.command_joint_positions(q)
        for _ in range(int(MOVE_TIMEOUT_S * SENSOR_HZ)):
            self._sense(fsm)
            if float(np.max(np.abs(w.joint_positions() - q))) < 3e-3:
                return True
        return False

    # ------------------------------------------------------------------ one trial
    def trial(self, vertex: int, fruit: NDArray[np.float64], seed: int) -> GraspTrial:
        w = self.world
        appr = self.approach.trial(self.controller, fruit, seed, None)  # resets the world first
        t0 = w.time_s - appr.time_s
        if appr.outcome != "contact":
            return GraspTrial(vertex, f"approach:{appr.outcome}", False, False, math.nan, appr.time_s, "")
        w.events()  # drain the approach's events
        fsm = GripperFsm(self.fsm_config, w.time_s)
        fsm.on_fingers(w.time_s, self._closure())
        if not fsm.request_arm(w.time_s, True).accepted:
            raise BenchError(f"gripper refused to arm at contact: {fsm.detail}")
        closed_at: float | None = None
        for _ in range(int(GRASP_TIMEOUT_S * SENSOR_HZ)):
            kinds = self._sense(fsm)
            if "closing" in kinds:
                closed_at = w.time_s
            if fsm.state in (GripperState.HOLDING, GripperState.FAULT):
                break
        grasped = any(e.kind == "fruit_grasped" for e in w.events())
        false_close = closed_at is not None and not grasped
        if fsm.state != GripperState.HOLDING:
            return GraspTrial(vertex, "grasp_fault", False, false_close, math.nan, appr.time_s, fsm.detail)
        q_contact = w.joint_positions()
        try:
            q_detach = detach_configuration(self.geom, q_contact, self.pick)
            side = side_of(self.geom, fruit)
            q_store = store_configuration(self.geom, side, self.pick, float(q_contact[0]))
        except KinematicsError as exc:
            return GraspTrial(vertex, "no_detach_pose", False, false_close, math.nan, appr.time_s, str(exc))
        if not self._move(fsm, q_detach) or fsm.state != GripperState.HOLDING:
            return GraspTrial(vertex, "detach_failed", False, false_close, math.nan, appr.time_s, fsm.detail)
        if self._fruit().on_plant:
            return GraspTrial(vertex, "still_on_plant", False, false_close, math.nan, appr.time_s, fsm.detail)
        if not self._move(fsm, q_store) or fsm.state != GripperState.HOLDING:
            return GraspTrial(vertex, "store_failed", False, false_close, math.nan, appr.time_s, fsm.detail)
        if not fsm.request_release(w.time_s).accepted:
            raise BenchError(f"release refused while holding: {fsm.detail}")
        for _ in range(int(GRASP_TIMEOUT_S * SENSOR_HZ)):
            self._sense(fsm)
            if fsm.state != GripperState.RELEASING:
                break
        t_released = w.time_s
        for _ in range(int(SETTLE_S * SENSOR_HZ)):
            self._sense(fsm)
        state = self._fruit().state
        ok = state == IN_BIN and fsm.state == GripperState.OPEN
        outcome = "in_bin" if ok else f"fruit_state_{state}"
        return GraspTrial(vertex, outcome, ok, false_close, t_released - t0, appr.time_s, fsm.detail)

    # ------------------------------------------------------------------ leaf
    def leaf_test(self, rng: np.random.Generator, n: int) -> dict[str, Any]:
        """Synthetic beam blockages (leaf crossings and flickers) with the real fingers closing on nothing."""
        w = self.world
        w.reset()
        w.remove_fruit(self.approach.fruit_id)  # nothing between the fingers
        w.step(10)
        period = 1.0 / SENSOR_HZ
        results: list[dict[str, Any]] = []
        for k in range(n):
            if k % 2 == 0:  # a leaf 2-6 cm wide crossing at 0.05-0.5 m/s
                duration = float(rng.uniform(0.02, 0.06) / rng.uniform(0.05, 0.5))
            else:  # an edge flutter: 1-2 readings
                duration = float(rng.integers(1, 3)) * period
            blocked_readings = max(1, round(duration / period))
            fsm = GripperFsm(self.fsm_config, w.time_s)
            fsm.on_fingers(w.time_s, self._closure())
            fsm.request_arm(w.time_s, True)
            kinds: list[str] = []
            t_close = math.nan
            for i in range(blocked_readings + int(3.0 * SENSOR_HZ)):
                w.step(self.sensor_steps)
                t = w.time_s
                new = [tr.kind for tr in fsm.on_beam(t, i < blocked_readings)]
                closure = self._closure()
                new += [tr.kind for tr in fsm.on_fingers(t, closure)]
                new += [tr.kind for tr in fsm.tick(t)]
                w.command_gripper(fsm.command_closure)
                if "closing" in new:
                    t_close = t
                kinds += new
                reopened = w.gripper_closure() <= self.fsm_config.open_closure_max
                if fsm.state == GripperState.FAULT and reopened:
                    break
                if fsm.state == GripperState.ARMED and i > blocked_readings + 10:
                    break
            final, detail = fsm.state.name, fsm.detail
            rearm = fsm.request_arm(w.time_s, True).accepted if fsm.state == GripperState.FAULT else None
            results.append({"blocked_readings": blocked_readings, "closed": "closing" in kinds,
                            "final": final, "detail": detail, "rearmed": rearm,
                            "lost_s": (w.time_s - t_close) if "closing" in kinds else 0.0})
            w.command_gripper(0.0)
            for _ in range(int(0.5 * SENSOR_HZ)):
                w.step(self.sensor_steps)
        closes = [r for r in results if r["closed"]]
        return {
            "crossings": n,
            "debounce_readings": self.fsm_config.debounce_count,
            "sensor_hz": SENSOR_HZ,
            "close_rate": len(closes) / n if n else math.nan,
            "close_rate_flicker": float(np.mean([r["closed"] for r in results if r["blocked_readings"] <= 2]))
            if any(r["blocked_readings"] <= 2 for r in results) else math.nan,
            "close_rate_leaf": float(np.mean([r["closed"] for r in results if r["blocked_readings"] > 2]))
            if any(r["blocked_readings"] > 2 for r in results) else math.nan,
            "outcomes_after_close": {s: sum(r["final"] == s for r in closes) for s in sorted({r["final"]
                                                                                           for r in closes})},
            "rearm_ok_rate": float(np.mean([bool(r["rearmed"]) for r in closes])) if closes else math.nan,
            "time_lost_per_close_s": float(np.mean([r["lost_s"] for r in closes])) if closes else math.nan,
            "false_grasps": sum(r["final"] == "HOLDING" for r in results),
        }


def body(args: argparse.Namespace) -> dict[str, Any]:
    if args.trials < 1:
        raise BenchError(f"--trials must be >= 1, got {args.trials}")
    vertices = _vertices()
    bench = GraspBench(args.seed, args.pixel_noise, args.controller)
    trials: list[GraspTrial] = []
    for v, p in enumerate(vertices):
        for k in range(args.trials):
            trials.append(bench.trial(v, p, args.seed * 100_000 + v * 1000 + k))
        vt = [t for t in trials if t.vertex == v]
        print(f"bench grasp: vertex {v} at {np.round(p, 3).tolist()}: "
              f"{sum(t.success for t in vt)}/{len(vt)} in the bin", file=sys.stderr)
    rng = np.random.default_rng(args.seed + 7)
    leaf = bench.leaf_test(rng, args.leaf_crossings)
    per_vertex: dict[str, Any] = {}
    for v, p in enumerate(vertices):
        vt = [t for t in trials if t.vertex == v]
        ok = [t for t in vt if t.success]
        per_vertex[str(v)] = {
            "position_base": [float(x) for x in p],
            "success_rate": len(ok) / len(vt),
            "mean_time_s": float(np.mean([t.time_s for t in ok])) if ok else math.nan,
            "outcomes": {o: sum(t.outcome == o for t in vt) for o in sorted({t.outcome for t in vt})},
        }
    ok = [t for t in trials if t.success]
    out: dict[str, Any] = {
        "success_rate": len(ok) / len(trials),
        "false_closes": sum(t.false_close for t in trials),
        "trials": len(trials),
        "mean_time_s": float(np.mean([t.time_s for t in ok])) if ok else math.nan,
        "median_time_s": float(np.median([t.time_s for t in ok])) if ok else math.nan,
        "per_vertex": per_vertex,
        "outcomes": {o: sum(t.outcome == o for t in trials) for o in sorted({t.outcome for t in trials})},
        "leaf": leaf,
        "protocol": {"controller": args.controller, "trials_per_vertex": args.trials,
                     "pixel_noise_dn": args.pixel_noise, "sensor_hz": SENSOR_HZ,
                     "renderer": bench.world.renderer_name},
        "failures": [t.__dict__ for t in trials if not t.success],
    }
    bench.world.close()
    return out


def main(argv: list[str] | None = None) -> int:
    p = parser("grasp", __doc__.splitlines()[0] if __doc__ else "grasp benchmark")
    p.add_argument("--trials", type=int, default=50, help="approaches per vertex (default 50, Shi Table 4)")
    p.add_argument("--controller", default="shi_p", help="servo law for the approach (default shi_p)")
    p.add_argument("--pixel-noise", type=float, default=2.0, help="Gaussian image noise (DN, default 2)")
    p.add_argument("--leaf-crossings", type=int, default=40, help="synthetic leaf crossings (default 40)")
    return run("grasp", body, p, argv)


if __name__ == "__main__":
    raise SystemExit(main())
