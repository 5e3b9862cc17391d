#!/usr/bin/env python3
"""Shi et al. 2020 Fig. 13: the arm's workspace by Monte Carlo (4000 joint samples), and how much of the
pick box (eq. 7: -0.20 <= x <= 0.20, 0.30 <= |y| <= 0.50, 0.15 <= z <= 0.45 m in arm_base_link) the arm
reaches on each side of the aisle, for Table 1's waist range (+-80 deg) and for the configured one.

Usage (after `source scripts/env.sh`):  python scripts/workspace_fig13.py [--seed N] [--out DIR] [--json]
Writes DIR/workspace_fig13.png (default results/workspace/) and prints the reachable fractions; with --json
the last line of stdout is one JSON object.

"Reachable" = some joint vector within all joint ranges puts the palm centre on the point (any wrist pitch,
searched on a 1-degree grid); "reachable horizontally" = with the last link horizontal (the radial approach
the picker uses, picker_core.kinematics.solve_approach). Box points on a 2 cm grid.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from picker_core.kinematics import ArmGeometry, planar_ik, workspace_monte_carlo
from picker_core.resources import config_file
from picker_eval.paths import output_dir

BOX_X, BOX_Y, BOX_Z = (-0.20, 0.20), (0.30, 0.50), (0.15, 0.45)
TABLE1_WAIST = (math.radians(-80.0), math.radians(80.0))
GRID_M = 0.02


def box_points(side: float) -> np.ndarray:
    """(N, 3) grid points of the pick box in arm_base_link; side +1 = left (y > 0), -1 = right."""
    xs = np.arange(BOX_X[0], BOX_X[1] + 1e-9, GRID_M)
    ys = np.arange(BOX_Y[0], BOX_Y[1] + 1e-9, GRID_M)
    zs = np.arange(BOX_Z[0], BOX_Z[1] + 1e-9, GRID_M)
    g = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    g[:, 1] *= side
    return g


def reachable(geom: ArmGeometry, p: np.ndarray, waist: tuple[float, float], pitches: np.ndarray) -> bool:
    t1 = math.atan2(p[1], p[0])
    if not waist[0] <= t1 <= waist[1]:
        return False
    radial = math.hypot(p[0], p[1])
    lo, hi = geom.lower_array, geom.upper_array
    for pitch in pitches:
        sol = planar_ik(geom, radial, float(p[2]), float(pitch))
        if sol is None:
            continue
        t2, t3, t4 = sol
        t4 = (t4 + math.pi) % (2 * math.pi) - math.pi
        if lo[2] <= t2 <= hi[2] and lo[3] <= t3 <= hi[3] and lo[4] <= t4 <= hi[4]:
            return True
    return False


def fractions(geom: ArmGeometry, waist: tuple[float, float]) -> dict[str, float]:
    any_pitch = np.radians(np.arange(-180.0, 180.0, 1.0))
    out = {}
    for name, side in (("left", 1.0), ("right", -1.0)):
        pts = box_points(side)
        out[name] = float(np.mean([reachable(geom, p, waist, any_pitch) for p in pts]))
        out[f"{name}_horizontal"] = float(np.mean([reachable(geom, p, waist, np.zeros(1)) for p in pts]))
    return out


def plot(path: Path, samples: np.ndarray, samples_t1: np.ndarray, geom: ArmGeometry) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 4.6))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax.scatter(samples[:, 0], samples[:, 1], samples[:, 2], s=1, alpha=0.4, label="configured waist range")
    ax.scatter(
        samples_t1[:, 0], samples_t1[:, 1], samples_t1[:, 2], s=1, alpha=0.4, label="Table 1 (+-80 deg)"
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("Monte Carlo workspace, 4000 samples each")
    ax.legend(loc="upper left", fontsize=7, markerscale=6)
    for k, (i, j, lab) in enumerate(((0, 1, "top view (x-y)"), (1, 2, "front view (y-z)"))):
        a = fig.add_subplot(1, 3, 2 + k)
        a.scatter(samples[:, i], samples[:, j], s=1, alpha=0.3)
        a.scatter(samples_t1[:, i], samples_t1[:, j], s=1, alpha=0.3)
        for side in (1.0, -1.0):
            lo = [BOX_X[0], side * BOX_Y[0] if side > 0 else -BOX_Y[1], BOX_Z[0]]
            hi = [BOX_X[1], side * BOX_Y[1] if side > 0 else -BOX_Y[0], BOX_Z[1]]
            a.add_patch(
                plt.Rectangle((lo[i], lo[j]), hi[i] - lo[i], hi[j] - lo[j], fill=False, color="k", lw=1.5)
            )
        a.set_aspect("equal")
        a.set_xlabel("xyz"[i] + " (m)")
        a.set_ylabel("xyz"[j] + " (m)")
        a.set_title(lab + ", pick boxes (eq. 7)")
        a.grid(alpha=0.3)
    fig.suptitle(f"Shi Fig. 13: a2={geom.a2}, a3={geom.a3}, a4={geom.a4} m, d1={geom.d1} m (arm_base_link)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="output directory (default results/workspace)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    geom = ArmGeometry.from_yaml(config_file("robot.yaml"))
    if args.out is None:
        args.out = output_dir("results", "workspace")
    rng = np.random.default_rng(args.seed)
    samples = workspace_monte_carlo(geom, rng, 4000)
    samples_t1 = workspace_monte_carlo(geom, rng, 4000, waist_range=TABLE1_WAIST)
    args.out.mkdir(parents=True, exist_ok=True)
    png = args.out / "workspace_fig13.png"
    plot(png, samples, samples_t1, geom)
    configured = (geom.lower[1], geom.upper[1])
    result = {
        "samples": 4000,
        "seed": args.seed,
        "waist_range_deg_configured": [round(math.degrees(v), 1) for v in configured],
        "pick_box_reachable_configured": fractions(geom, configured),
        "pick_box_reachable_table1": fractions(geom, TABLE1_WAIST),
        "png": str(png),
    }
    for label in ("configured", "table1"):
        f = result[f"pick_box_reachable_{label}"]
        print(
            f"{label:>10}: pick box reachable left {f['left']:.1%} (horizontal {f['left_horizontal']:.1%}), "
            f"right {f['right']:.1%} (horizontal {f['right_horizontal']:.1%})",
            file=sys.stderr,
        )
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
