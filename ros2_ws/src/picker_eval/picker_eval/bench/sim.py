"""`scripts/bench.sh sim`: simulator speed.

In-process, free-running, on the default scenario (greenhouse_tomato) with the default camera rates of
config/sim_bridge.yaml, every camera rendering (the worst case of the full graph, where every camera has
a subscriber) while the chassis drives along the aisle and the arm moves. Reports

  rtf          sim seconds per wall second, physics + all cameras (goal >= 1.0)
  render_ms    {camera: median ms per frame}
  physics_hz   physics steps per wall second spent stepping (capacity without cameras)

plus rtf_no_cameras, the renderer, the same loop with PyBullet's default shadow-mapped EGL render as an
in-process baseline (render_speedup_vs_shadow_pass, rtf_ratio_vs_shadow_pass), per-camera frame counts,
and PNGs in results/sim/ (one frame per camera and the render-time distribution). `--node` also runs the
real sim_bridge process free-running (rtf 0, no subscribers) and reads its achieved RTF from `diagnostics`.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from picker_core.resources import config_file

from picker_eval.bench.common import BenchError, parser, run
from picker_eval.domain import claim_domain, ros_env

CAMERA_RATE_KEYS = {
    "stereo": "stereo_rate_hz",
    "fixed_camera": "fixed_camera_rate_hz",
    "hand_camera": "hand_camera_rate_hz",
}
CAMERA_MEMBERS = {
    "stereo": ("stereo_left", "stereo_right"),
    "fixed_camera": ("fixed_camera",),
    "hand_camera": ("hand_camera",),
}


def default_rates(config: Path) -> dict[str, float]:
    try:
        params = yaml.safe_load(config.read_text())["/**"]["ros__parameters"]
        return {cam: float(params[key]) for cam, key in CAMERA_RATE_KEYS.items()}
    except (OSError, KeyError, TypeError, yaml.YAMLError) as exc:
        raise BenchError(f"cannot read camera rates from {config}: {exc}") from exc


def measure(
    scenario: str,
    seed: int,
    duration_s: float,
    rates: dict[str, float],
    renderer: str,
    out: Path | None,
    single_pass: bool = True,
    realism: str = "ideal",
) -> dict[str, Any]:
    from picker_world.bridge import RateGate
    from picker_world.world import World

    world = World(scenario, seed, renderer=renderer, overrides={"realism": realism})
    if not world.realism.camera.shadows:  # the shadows dial chooses the shadow-mapped pass itself
        world.egl_single_pass = single_pass
    try:
        gates = {cam: RateGate(r) for cam, r in rates.items()}
        render_ms: dict[str, list[float]] = {cam: [] for cam in rates}
        render_cpu_ms: dict[str, list[float]] = {cam: [] for cam in rates}
        physics_wall = 0.0
        n_steps = int(round(duration_s / world.time_step))
        q0 = world.joint_positions()
        world.set_base_twist(0.2, 0.0)
        t_start = time.perf_counter()
        cpu_start = time.process_time()
        for k in range(n_steps):
            if k % 24 == 0:  # a slow waist/elbow sweep at 10 Hz command rate
                t = world.time_s
                world.command_joint_velocities([0.0, 0.3 * math.sin(t), 0.0, 0.2 * math.cos(t), 0.0])
            t0 = time.perf_counter()
            world.step()
            physics_wall += time.perf_counter() - t0
            for cam, gate in gates.items():
                if gate.due(world.time_s):
                    t0, c0 = time.perf_counter(), time.process_time()
                    for member in CAMERA_MEMBERS[cam]:
                        frame = world.render(member)
                    render_ms[cam].append((time.perf_counter() - t0) * 1e3)
                    render_cpu_ms[cam].append((time.process_time() - c0) * 1e3)
                    if out is not None and len(render_ms[cam]) == 2:
                        save_frame(out / f"frame_{cam}.png", frame.rgb)
        wall = time.perf_counter() - t_start
        cpu = time.process_time() - cpu_start
        sim = world.time_s
        moved = float(np.linalg.norm(world.joint_positions() - q0))
        return {
            "renderer": world.renderer_name,
            "sim_s": sim,
            "wall_s_loop": wall,
            "rtf": sim / wall,
            "rtf_no_cameras": sim / physics_wall,
            # CPU seconds (all threads: EGL rasterises on both cores) per sim second, and its inverse
            "cpu_s_per_sim_s": cpu / sim,
            "rtf_if_alone_on_one_core": sim / cpu,
            "physics_hz": n_steps / physics_wall,
            # per camera group: ms for one frame (the stereo entry is the pair: left + right)
            "render_ms": {cam: statistics.median(v) if v else math.nan for cam, v in render_ms.items()},
            "render_ms_p90": {
                cam: float(np.percentile(v, 90)) if v else math.nan for cam, v in render_ms.items()
            },
            "render_cpu_ms": {
                cam: statistics.median(v) if v else math.nan for cam, v in render_cpu_ms.items()
            },
            "load_average_1min": os.getloadavg()[0],
            "frames": {cam: len(v) for cam, v in render_ms.items()},
            "camera_rates_hz": rates,
            "arm_moved_rad": moved,
            "fruits": len(world.fruits()),
            "_render_samples": render_ms,
        }
    finally:
        world.close()


def save_frame(path: Path, rgb: np.ndarray) -> None:
    import cv2

    cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


def plot(out: Path, samples: dict[str, list[float]], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    data = [v for v in samples.values() if v]
    ax.boxplot(data)
    ax.set_xticks(range(1, len(data) + 1), [k for k, v in samples.items() if v])
    ax.set_ylabel("render time per frame (ms)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "render_ms.png", dpi=110)
    plt.close(fig)


def node_rtf(seconds: float, scenario: str) -> dict[str, Any]:
    """Run the sim_bridge process free-running (rtf 0), no subscribers; read its diagnostics."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    env = ros_env(claim_domain(220, 232))  # a private domain for the process and this listener
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    cmd = [
        sys.executable,
        "-m",
        "picker_sim.sim_bridge_node",
        "--ros-args",
        "-p",
        f"scenario:={scenario}",
        "-p",
        "rtf:=0.0",
    ]
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    rclpy.init()
    node = rclpy.create_node("bench_sim_listener")
    got: list[dict[str, str]] = []

    def on_diag(msg: DiagnosticArray) -> None:
        got.append({kv.key: kv.value for kv in msg.status[0].values})

    node.create_subscription(DiagnosticArray, "diagnostics", on_diag, 10)

    deadline = time.monotonic() + seconds + 20.0
    first: float | None = None
    try:
        while time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
            if got and first is None:
                first = time.monotonic()
            if first is not None and time.monotonic() - first > seconds:
                break
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        proc.send_signal(2)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
    if len(got) < 3:
        raise BenchError("no diagnostics from the sim_bridge process (did it start? try it by hand)")
    rtfs = [float(g["rtf_achieved"]) for g in got[2:] if g.get("rtf_achieved") not in (None, "nan")]
    return {
        "node_rtf_free_run_no_subscribers": statistics.median(rtfs) if rtfs else math.nan,
        "node_diagnostics_samples": len(got),
    }


def body(args: argparse.Namespace) -> dict[str, Any]:
    rates = default_rates(config_file("sim_bridge.yaml"))
    if args.duration <= 0:
        raise BenchError(f"--duration must be > 0 s, got {args.duration}")
    res = measure(args.scenario, args.seed, args.duration, rates, args.renderer, args.out, realism=args.realism)
    res["realism"] = args.realism
    samples = res.pop("_render_samples")
    if args.baseline_duration > 0 and res["renderer"] == "egl":
        # Same process, same scenario: PyBullet's default two-pass (shadow-mapped) EGL render.
        base = measure(args.scenario, args.seed, args.baseline_duration, rates, args.renderer, None, False)
        res["baseline_shadow_pass"] = {
            "rtf": base["rtf"],
            "render_ms": base["render_ms"],
            "sim_s": base["sim_s"],
        }
        res["render_speedup_vs_shadow_pass"] = {
            cam: base["render_ms"][cam] / v for cam, v in res["render_ms"].items() if v and v > 0
        }
        res["rtf_ratio_vs_shadow_pass"] = res["rtf"] / base["rtf"]
    plot(args.out, samples, f"{args.scenario}, {res['renderer']}: rtf {res['rtf']:.2f}")
    res["scenario"] = args.scenario
    if args.node:
        res.update(node_rtf(10.0, args.scenario))
    print(
        f"bench sim: rtf {res['rtf']:.2f} with all cameras ({res['renderer']}), {res['rtf_no_cameras']:.1f} "
        f"without; render ms {', '.join(f'{k} {v:.0f}' for k, v in res['render_ms'].items())}",
        file=sys.stderr,
    )
    return res


def main(argv: Sequence[str] | None = None) -> int:
    p = parser("sim", "simulator real-time factor, render times and physics rate")
    p.add_argument("--scenario", default="greenhouse_tomato")
    p.add_argument("--duration", type=float, default=20.0, help="sim seconds to run (default 20)")
    p.add_argument("--renderer", default="auto", choices=("auto", "egl", "tiny"))
    p.add_argument("--realism", default="ideal", help="realism profile of the world (ideal, lab, field)")
    p.add_argument("--baseline-duration", type=float, default=5.0,
                   help="sim seconds of the shadow-pass EGL baseline run in the same process (0 = skip)")
    p.add_argument("--node", action="store_true", help="also measure the sim_bridge process (free-run)")
    return run("sim", body, p, argv)


if __name__ == "__main__":
    raise SystemExit(main())
