"""`scripts/bench.sh harvest`: whole-graph harvests through scripts/harvest.sh, figures from the recorded bag.

Every figure comes from the run's own report (scripts/evaluate.sh on the bag), i.e. from what the nodes did in
the simulator; the perception in the loop works from rendered pixels only.
Default: greenhouse_tomato (one aisle, both sides). `--lab-hanger` adds Shi's Table 5 rig, 5 arrangements.
`--seeds N` harvests seeds SEED .. SEED+N-1 and pools them (fruit in the bin over ripe reachable fruit of all
runs; sim seconds over fruit picked), with every run's figures under `per_seed`: one run is one sample, and a
fruit more or less moves a 17-fruit aisle's success rate by 0.06.
"""

from __future__ import annotations

import json
import os
import re
import statistics
import subprocess
import sys
from typing import Any

from picker_core.servo.laws import CONTROLLERS

from picker_eval.bench.common import BenchError, parser, run
from picker_eval.paths import output_dir, run_root

KEYS = ("success_rate", "unripe_picked", "mean_cycle_s", "fruits_ripe_reachable", "picked",
        "picked_ripe_reachable", "failed_by_reason", "driving_share")


def pooled(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The figures of several seeded runs together: success = fruit in the bin / ripe reachable fruit over
    all runs, mean_cycle_s = picked-weighted (sim s per fruit over all runs), counts summed, plus the spread
    of the per-run success rates and cycle times (min, median, max)."""
    if not runs:
        raise BenchError("no runs to pool")
    reach = sum(int(r.get("fruits_ripe_reachable") or 0) for r in runs)
    in_bin = sum(int(r.get("picked_ripe_reachable") or 0) for r in runs)
    picked = sum(int(r.get("picked") or 0) for r in runs)
    cycle_s = sum(float(r["mean_cycle_s"]) * int(r.get("picked") or 0) for r in runs
                  if r.get("mean_cycle_s") is not None)
    reasons: dict[str, int] = {}
    for r in runs:
        for k, v in (r.get("failed_by_reason") or {}).items():
            reasons[k] = reasons.get(k, 0) + int(v)

    def spread(key: str) -> dict[str, float] | None:
        vals = sorted(float(r[key]) for r in runs if r.get(key) is not None)
        if not vals:
            return None
        return {"min": vals[0], "median": statistics.median(vals), "max": vals[-1]}

    return {
        "runs": len(runs),
        "seeds": [r.get("seed") for r in runs],
        "success_rate": in_bin / reach if reach else None,
        "unripe_picked": sum(int(r.get("unripe_picked") or 0) for r in runs),
        "mean_cycle_s": cycle_s / picked if picked else None,
        "fruits_ripe_reachable": reach,
        "picked_ripe_reachable": in_bin,
        "picked": picked,
        "failed_by_reason": reasons,
        "success_rate_per_run": spread("success_rate"),
        "mean_cycle_s_per_run": spread("mean_cycle_s"),
        "rtf": spread("rtf"),
        "completed": all(bool(r.get("completed")) for r in runs),
    }


def _harvest(scenario: str, seed: int, args, extra: list[str]) -> dict[str, Any]:  # noqa: ANN001
    run_name = f"bench_{scenario}_s{seed}_{os.getpid()}"
    law = ["--controller", args.controller] if args.controller else []  # none: the scenario's default
    source = ["--global", args.global_source] if args.global_source else []
    realism = ["--realism", args.realism] if args.realism else []  # none: the scripts' default
    # harvest.sh writes bags/RUN and log/RUN of its own checkout: the run root's.
    root = run_root()
    cmd = [str(root / "scripts" / "harvest.sh"), "--scenario", scenario, "--seed", str(seed), "--rtf",
           str(args.rtf), *law, *source, *realism, "--run", run_name, "--timeout", str(args.timeout), *extra]
    print(f"bench harvest: {' '.join(cmd[1:])}", file=sys.stderr, flush=True)
    proc = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=args.timeout + 600)
    metrics_path = output_dir("bags", run_name, root) / "report" / "metrics.json"
    out: dict[str, Any] = {"run": run_name, "seed": seed, "exit_code": proc.returncode}
    chosen = re.search(r"\bcontroller (\w+)", proc.stdout)  # harvest.sh's first line names its choice
    out["controller"] = chosen.group(1) if chosen else args.controller
    chosen = re.search(r"\bglobal (\w+)", proc.stdout)
    out["global_source"] = chosen.group(1) if chosen else args.global_source
    chosen = re.search(r"\brealism (\w+)", proc.stdout)
    out["realism"] = chosen.group(1) if chosen else args.realism
    if not metrics_path.is_file():
        tail = (proc.stderr.strip().splitlines() or proc.stdout.strip().splitlines() or ["no output"])[-1]
        raise BenchError(f"{scenario} seed {seed}: no report ({tail})")
    m = json.loads(metrics_path.read_text())
    h = m.get("harvest", m)
    out.update({k: h.get(k) for k in KEYS})
    missed = m.get("missed") or {}
    out["missed_by_reason"] = missed.get("by_reason") if missed.get("available") else None
    try:
        summary = json.loads((output_dir("log", run_name, root) / "summary.json").read_text())
        out["rtf"] = summary.get("rtf")
        out["processes"] = summary.get("processes")  # peak RSS (MiB) and CPU s per node process
        out["perception"] = summary.get("perception")  # per-frame processing ms per perception node
        out["sim_duration_s"] = h.get("sim_duration_s")
        out["wall_s"] = summary.get("wall_s")
    except (OSError, ValueError):
        out["rtf"] = None
    out["completed"] = proc.returncode == 0
    return out


def _body(args) -> dict[str, Any]:  # noqa: ANN001
    if not 1 <= args.seeds <= 100:
        raise BenchError(f"--seeds must be in [1, 100], got {args.seeds}")
    extra = [] if args.aisles is None else ["--aisles", str(args.aisles)]
    if args.aisle_length is not None:
        extra += ["--aisle-length", str(args.aisle_length)]
    for kv in args.set:
        extra += ["--set", kv]
    node_params = [a for spec in args.param for a in ("--param", spec)]
    extra += node_params
    res: dict[str, Any] = {"scenario": args.scenario, "controller": args.controller,
                           "global_source": args.global_source, "realism": args.realism, "rtf_target": args.rtf}
    if args.param:
        res["params"] = list(args.param)
    if not args.lab_hanger_only:
        if args.seeds == 1:
            res.update(_harvest(args.scenario, args.seed, args, extra))
        else:
            per_seed = [_harvest(args.scenario, args.seed + k, args, extra) for k in range(args.seeds)]
            res.update(pooled(per_seed))
            res["per_seed"] = per_seed
            res["controller"] = per_seed[0].get("controller")
            res["global_source"] = per_seed[0].get("global_source")
            res["realism"] = per_seed[0].get("realism")
    if args.lab_hanger or args.lab_hanger_only:
        per = []
        for k in range(5):
            r = _harvest("lab_hanger", args.seed + k, args, ["--set", f"arrangement={k}", *node_params])
            r["arrangement"] = k
            per.append(r)
        res["lab_hanger"] = per
    return res


def main(argv: list[str] | None = None) -> int:
    p = parser("harvest", __doc__ or "")
    p.add_argument("--scenario", default="greenhouse_tomato")
    p.add_argument("--controller", default=None, choices=CONTROLLERS,
                   help="servo law (default: the scenario's, as harvest.sh: mehta_tsmc, shi_p on Shi's rigs)")
    p.add_argument("--global", dest="global_source", default=None, choices=("stereo", "fixed", "both"),
                   help="global fruit source (default: the scenario's, as harvest.sh)")
    p.add_argument("--rtf", type=float, default=1.0, help="1 = real time (default), 0 = free-run")
    p.add_argument("--realism", default=None, help="realism profile (ideal, lab, field; default: harvest.sh's)")
    p.add_argument("--aisles", type=int, default=None)
    p.add_argument("--aisle-length", type=float, default=None)
    p.add_argument("--set", action="append", default=[], metavar="PARAM=VALUE",
                   help="scenario parameter override, as harvest.sh --set (repeatable)")
    p.add_argument("--param", action="append", default=[], metavar="NODE:NAME=VALUE",
                   help="a node's ROS parameter, as harvest.sh --param (repeatable)")
    p.add_argument("--seeds", type=int, default=1,
                   help="harvest seeds SEED .. SEED+N-1 and pool them (default 1: one run)")
    p.add_argument("--timeout", type=float, default=1800.0, help="wall seconds per harvest")
    p.add_argument("--lab-hanger", action="store_true", help="also Shi's Table 5 rig, 5 arrangements")
    p.add_argument("--lab-hanger-only", action="store_true", help="only Shi's Table 5 rig, 5 arrangements")
    return run("harvest", _body, p, argv)


if __name__ == "__main__":
    raise SystemExit(main())
