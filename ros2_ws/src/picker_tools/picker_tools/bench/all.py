"""`scripts/bench.sh all`: run every benchmark, print one table beside the papers' figures, write docs/RESULTS.md."""

from __future__ import annotations

import datetime as dt
import json
import subprocess
import sys
import time
from typing import Any

from picker_tools.bench.common import ROOT, BenchError, machine, parser, run

# (benchmark, key path, ours-label, paper figure, goal)
ROWS: list[tuple[str, str, str, str, str]] = [
    ("stereo", "ripeness_accuracy", "ripeness accuracy", "0.928 (Shi)", ">= 0.99"),
    ("stereo", "range_mean_abs_cm", "ranging mean abs. error (cm)", "0.485 (Shi)", "<= 0.25"),
    ("stereo", "range_p90_abs_cm", "ranging p90 abs. error (cm)", "< 1.0 (Shi, 90 %)", "<= 0.5"),
    ("stereo", "range_max_abs_cm", "ranging max abs. error (cm)", "2.0 (Shi)", "<= 1.0"),
    ("stereo", "latency_ms_median", "stereo latency per pair (ms)", "-", "<= 15"),
    ("stereo", "speedup_vs_sgbm", "speed-up vs StereoSGBM", "-", ">= 5"),
    ("depth", "max_rel_error_ge_450mm", "fixed-camera depth max rel. error >= 450 mm", "< 0.02 (Mehta)", "< 0.01"),
    ("depth", "occluded_40_rel_error", "depth rel. error, 40 % occluded", "biased by sqrt(gamma_A)", "< 0.03"),
    ("servo", "controllers.shi_p.median_error_mm", "servo median error shi_p (mm)", "-", "<= 3"),
    ("servo", "controllers.mehta_exp.median_error_mm", "servo median error mehta_exp (mm)", "15.2 (Mehta 3D acc.)",
     "<= 3"),
    ("servo", "controllers.mehta_tsmc.median_error_mm", "servo median error mehta_tsmc (mm)", "-", "<= 3"),
    ("servo", "controllers.mehta_tsmc.max_error_mm", "servo max error mehta_tsmc (mm)", "26.3 (Mehta)", "<= 8"),
    ("servo", "controllers.mehta_tsmc.within_bound_rate", "finite-time bound respected", "-", "1.0"),
    ("grasp", "success_rate", "pick-box vertices success", "0.915 (Shi Table 4)", ">= 0.98"),
    ("grasp", "false_closes", "false closes", "-", "0"),
    ("grasp", "trials", "grasp trials behind the success figure", "400 (Shi, 8 x 50)", "400"),
    ("harvest", "success_rate", "greenhouse harvest success", "0.9245 (Shi)", ">= 0.97"),
    ("harvest", "mean_cycle_s", "mean cycle per fruit (s)", "20.06 (Shi)", "<= 8"),
    ("harvest", "unripe_picked", "unripe picked", "0 (Shi)", "0"),
    ("sim", "rtf", "simulator real-time factor, every camera rendering", "-", ">= 1.0"),
    ("harvest", "rtf", "whole-graph achieved real-time factor (free-run)", "-", "-"),
    ("record", "lost_messages", "recorder lost messages", "-", "0"),
]
BENCHES = ["sim", "stereo", "depth", "servo", "grasp", "harvest", "record"]


def _get(d: dict[str, Any], path: str) -> Any:
    for k in path.split("."):
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def _body(args) -> dict[str, Any]:  # noqa: ANN001
    results: dict[str, Any] = {}
    errors: dict[str, str] = {}
    for name in args.only or BENCHES:
        if args.from_results:
            saved = ROOT / "results" / name / f"{name}.json"
            if saved.is_file():
                results[name] = json.loads(saved.read_text())
            else:
                errors[name] = "not run"
            continue
        t0 = time.monotonic()
        print(f"bench all: running {name} ...", file=sys.stderr, flush=True)
        proc = subprocess.run([sys.executable, "-m", f"picker_tools.bench.{name}", "--json", "--seed",
                               str(args.seed)], capture_output=True, text=True, cwd=ROOT)
        lines = [ln for ln in proc.stdout.splitlines() if ln.strip().startswith("{")]
        if proc.returncode != 0 or not lines:
            errors[name] = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            continue
        results[name] = json.loads(lines[-1])
        results[name]["bench_wall_s"] = round(time.monotonic() - t0, 1)
    if not results:
        raise BenchError(f"every benchmark failed: {errors}")
    table = [("benchmark", "figure", "ours", "paper", "goal")]
    for bench, key, label, paper, goal in ROWS:
        v = _get(results.get(bench, {}), key)
        if bench in errors:
            shown = "not run" if errors[bench] == "not run" else "failed: " + errors[bench]
        elif v is None:
            shown = "n/a"
        else:
            shown = f"{v:.4g}" if isinstance(v, float) else str(v)
        table.append((bench, label, shown, paper, goal))
    width = [max(len(r[i]) for r in table) for i in range(5)]
    text = "\n".join("  ".join(c.ljust(w) for c, w in zip(r, width)) for r in table)
    print(text, file=sys.stderr)
    how = ("collected by `scripts/bench.sh all --from-results` from the last run of each benchmark "
           "(`scripts/bench.sh NAME --json`; seeds and wall times in results/NAME/NAME.json)"
           if args.from_results else f"produced by `scripts/bench.sh all --json --seed {args.seed}`")
    md = ["# Results", "",
          f"Figures {how} on {dt.datetime.now().strftime('%Y-%m-%d %H:%M')} ({json.dumps(machine())}).", "",
          "| " + " | ".join(table[0]) + " |", "|" + "---|" * 5]
    md += ["| " + " | ".join(r) + " |" for r in table[1:]]
    md += ["", "Full JSON of each benchmark: `results/NAME/NAME.json`; plots beside it. Notes:",
           "- servo figures come from the in-process loop (rendered hand-camera pixels -> the nodes' pure "
           "controllers -> simulated joints), not from the ROS graph;",
           "- wall-clock figures were measured while other jobs loaded the 2-core machine (load average 2-8); "
           "the benchmark JSON files also carry CPU-time figures.", ""]
    if errors:
        md += ["Failed benchmarks: " + "; ".join(f"{k}: {v}" for k, v in errors.items()), ""]
    (ROOT / "docs" / "RESULTS.md").write_text("\n".join(md))
    return {"benchmarks": results, "errors": errors}


def main(argv: list[str] | None = None) -> int:
    p = parser("all", __doc__ or "")
    p.add_argument("--only", nargs="*", default=None, help="subset of " + ", ".join(BENCHES))
    p.add_argument("--from-results", action="store_true",
                   help="do not run: tabulate the last results/NAME/NAME.json of each benchmark")
    return run("all", _body, p, argv)


if __name__ == "__main__":
    raise SystemExit(main())
