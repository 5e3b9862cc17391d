"""`python -m picker_eval.bench.servo_paper [--seed N] [--json]`: the papers' numerical simulations.

Mehta & Burks 2014 §6 (three fruit/estimate pairs, eq. 57 gains, 0.5 px noise): Figs. 2-7 (Euclidean
trajectory, image trajectory, rotation error, translation error, angular and linear velocity).
Mehta et al. 2019 §5 (O* = [500 400 2500] mm, 1 px noise): Figs. 3-5, plus the settling-time bound check
over `--runs` seeded runs. Shi et al. 2020 Fig. 13: the arm's Monte Carlo workspace.
Plots and JSON go to results/servo_paper/; pure numerics (no ROS, no PyBullet).
JSON keys: within_bound_rate, reached_rate, runs, time_to_fruit_2019_s, final_pixel_error_2014_px, ...
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np
from picker_core.kinematics import ArmGeometry, workspace_monte_carlo
from picker_core.resources import config_file
from picker_core.servo.paper_sim import PAIRS_2014, PaperRun, bound_monte_carlo, run_2014, run_2019

from picker_eval.bench.common import parser, run

STYLES = ("-", "--", "-.")


def _plots_2014(runs: list[PaperRun], out: Path) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    for k, (r, (fruit, _)) in enumerate(zip(runs, PAIRS_2014)):
        ax.plot(*r.position.T, STYLES[k], label=f"({k + 1})")
        ax.scatter(*fruit, marker="o", s=30)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.legend()
    ax.set_title("Fig. 2: end-effector trajectories and fruits")
    fig.savefig(out / "mehta2014_fig2_trajectory.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for k, r in enumerate(runs):
        rot = r.phase == 0
        ax.plot(r.pixel_true[rot, 0], r.pixel_true[rot, 1], "-", label=f"({k + 1}) rotation")
        ax.plot(r.pixel_true[~rot, 0], r.pixel_true[~rot, 1], "--", label=f"({k + 1}) translation")
    ax.plot([320], [240], "k+", ms=12)
    ax.set_xlim(-2000, 1000)
    ax.invert_yaxis()
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title("Fig. 3: image-space trajectories (p_d = [320 240])")
    ax.legend(fontsize=7)
    fig.savefig(out / "mehta2014_fig3_image.png", dpi=110)
    plt.close(fig)

    series = [
        ("fig4_rotation_error", lambda r: r.e_omega, "e_w (rad)", ("e_w1", "e_w2", "e_w3")),
        ("fig5_translation_error", lambda r: r.e_v, "e_v (px, px, mm)", ("e_v1x", "e_v1y", "e_v2")),
        ("fig6_angular_velocity", lambda r: r.twist[:, 3:], "w_c (rad/s)", ("w_x", "w_y", "w_z")),
        ("fig7_linear_velocity", lambda r: r.twist[:, :3], "v_c (mm/s)", ("v_x", "v_y", "v_z")),
    ]
    for fname, get, ylabel, names in series:
        fig, axes = plt.subplots(3, 1, figsize=(6, 6), sharex=True)
        for k, r in enumerate(runs):
            y = get(r)
            for i in range(3):
                axes[i].plot(r.t, y[:, i], STYLES[k], lw=1)
        for i in range(3):
            axes[i].set_ylabel(names[i])
            axes[i].grid(True, alpha=0.3)
        axes[0].set_title(f"{fname.split('_', 1)[0].capitalize()}: {ylabel}")
        axes[-1].set_xlabel("t (s)")
        fig.tight_layout()
        fig.savefig(out / f"mehta2014_{fname}.png", dpi=110)
        plt.close(fig)


def _plots_2019(r: PaperRun, out: Path) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    rot = r.phase == 0
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(r.pixel_true[rot, 0], r.pixel_true[rot, 1], "r:", label="rotation")
    ax.plot(r.pixel_true[~rot, 0], r.pixel_true[~rot, 1], "b-", label="translation")
    ax.invert_yaxis()
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title("Fig. 3: image-space trajectory (TSMC)")
    ax.legend()
    fig.savefig(out / "mehta2019_fig3_image.png", dpi=110)
    plt.close(fig)
    for fname, y, names in (("fig4_rotation_error", r.e_omega, ("e_w1", "e_w2", "e_w3")),
                            ("fig5_translation_error", r.e_v, ("e_v1x (px)", "e_v1y (px)", "e_v2 (mm)"))):
        fig, axes = plt.subplots(3, 1, figsize=(6, 6), sharex=True)
        for i in range(3):
            axes[i].plot(r.t, y[:, i], lw=1)
            axes[i].set_ylabel(names[i])
            axes[i].grid(True, alpha=0.3)
        axes[-1].set_xlabel("t (s)")
        axes[0].set_title(f"{fname.split('_', 1)[0].capitalize()} (bound: rotation {r.bound_rotation:.2f} s, "
                          f"translation {r.bound_translation:.2f} s)")
        fig.tight_layout()
        fig.savefig(out / f"mehta2019_{fname}.png", dpi=110)
        plt.close(fig)


def _plot_workspace(seed: int, out: Path) -> dict[str, float]:
    """Shi Fig. 13: 4000 Monte Carlo palm positions (Table 1 ranges, waist +-80 deg) and the pick box."""
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    geom = ArmGeometry.from_yaml(config_file("robot.yaml"))
    table1_waist = (-math.radians(80), math.radians(80))
    pts = workspace_monte_carlo(geom, np.random.default_rng(seed), 4000, table1_waist)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    box = {"x": (-0.2, 0.2), "y": (0.3, 0.5), "z": (0.15, 0.45)}
    views = ((1, 2, "view along x"), (0, 2, "view along y"), (0, 1, "view along z"))
    for ax, (i, j, title) in zip(axes, views):
        ax.scatter(pts[:, i], pts[:, j], s=2, alpha=0.5)
        (a0, a1), (b0, b1) = box["xyz"[i]], box["xyz"[j]]
        ax.plot([a0, a1, a1, a0, a0], [b0, b0, b1, b1, b0], "r-", lw=1.5, label="pick box (eq. 7)")
        ax.set_xlabel(f"{'xyz'[i]} (m)")
        ax.set_ylabel(f"{'xyz'[j]} (m)")
        ax.set_title(f"Fig. 13: {title}")
        ax.set_aspect("equal")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "shi2020_fig13_workspace.png", dpi=110)
    plt.close(fig)
    radial = np.hypot(pts[:, 0], pts[:, 1])
    return {"workspace_radial_min_m": float(radial.min()), "workspace_radial_max_m": float(radial.max())}


def body(args: argparse.Namespace) -> dict[str, Any]:
    runs14 = run_2014(args.seed)
    r19 = run_2019(args.seed)
    mc = bound_monte_carlo(args.runs, args.seed)
    _plots_2014(runs14, args.out)
    _plots_2019(r19, args.out)
    ws = _plot_workspace(args.seed, args.out)
    return {
        **ws,
        "runs": int(len(mc.t_stop)),
        "within_bound_rate": float(np.mean(mc.within_bound)),
        "reached_rate": float(np.mean(mc.reached)),
        "bound_use_max": float(np.max(np.maximum(mc.t_xy_settle, mc.t_stop) / mc.bound_translation)),
        "time_to_fruit_2019_s": r19.t_rotation + r19.t_stop,
        "bound_2019_s": r19.bound_rotation + r19.bound_translation,
        "final_pixel_error_2014_px": [r.final_pixel_error for r in runs14],
        "final_axis_error_2014_mm": [r.final_position_error_mm for r in runs14],
        "time_to_fruit_2014_s": [r.t_rotation + r.t_stop for r in runs14],
    }


def main(argv: list[str] | None = None) -> int:
    p = parser("servo_paper", "Mehta 2014 / 2019 numerical simulations and the finite-time bound check")
    p.add_argument("--runs", type=int, default=100, help="seeded TSMC runs for the bound check (default 100)")
    return run("servo_paper", body, p, argv)


if __name__ == "__main__":
    raise SystemExit(main())
