"""`scripts/bench.sh harvest`: whole-graph harvests through scripts/harvest.sh, figures from the recorded bag.

Every figure comes from the run's own report (scripts/evaluate.sh on the bag), i.e. from what the nodes did in
the simulator; the perception in the loop works from rendered pixels only.
Default: greenhouse_tomato (one aisle, both sides). `--lab-hanger` adds Shi's Table 5 rig, 5 arrangements.
`--seeds N` harvests seeds SEED .. SEED+N-1 and pools them (picker_eval.pooling: fruit in the bin over ripe
fruit in reach of all runs, with Wilson and seed-bootstrap 95 % intervals; Bac's indicators the same way;
sim seconds over fruit picked), with every run's figures under `per_seed`: a fruit more or less moves a
17-fruit aisle's success rate by 0.06.
`--compare KEY=A,B` harvests the same seeds under two values of one setting (KEY: controller, global,
realism, or a node parameter NODE:NAME) and reports the second minus the first with Newcombe's paired
interval over the fruit (the same seed gives the same world and fruit ids); runs alternate A, B per seed.
`--rescore FILE` harvests nothing: it re-evaluates the bags of an earlier batch (FILE, its JSON) with the
analysis as it is now and pools them again (harvests are the scarce resource; the analysis may change).
Each run's `phase_breakdown_s` is where its cycle went (seconds per fruit by phase,
picker_eval.analysis.timing), its `kinematic_bound_s` the time the joints' limits allow and
`cycle_over_bound` the ratio; pooled, weighted by fruit picked.
"""

from __future__ import annotations

import copy
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

from picker_core.servo.laws import CONTROLLERS

from picker_eval.bench.common import BenchError, parser, run
from picker_eval.paths import output_dir, run_root
from picker_eval.pooling import PoolingError, compare, run_summary
from picker_eval.pooling import pooled as _pooled

COMPARE_KEYS = {"controller": "controller", "global": "global_source", "realism": "realism"}


def pooled(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """picker_eval.pooling.pooled with a BenchError for nothing to pool."""
    try:
        return _pooled(runs)
    except PoolingError as exc:
        raise BenchError(str(exc)) from None


def parse_compare(spec: str) -> tuple[str, list[str]]:
    """`KEY=A,B` -> (KEY, [A, B]); KEY one of COMPARE_KEYS or NODE:NAME (a node parameter)."""
    key, sep, values = spec.partition("=")
    vals = [v.strip() for v in values.split(",") if v.strip()]
    if not sep or len(vals) != 2:
        raise BenchError(f"--compare needs KEY=A,B with two values, got {spec!r}")
    if key not in COMPARE_KEYS and not re.fullmatch(r"[a-z_]+:[a-z_][a-z0-9_.]*", key):
        raise BenchError(f"--compare KEY must be one of {', '.join(COMPARE_KEYS)} or NODE:NAME, got {key!r}")
    if key == "controller" and any(v not in CONTROLLERS for v in vals):
        raise BenchError(f"--compare controller values must be among {', '.join(CONTROLLERS)}, got {vals}")
    if key == "global" and any(v not in ("stereo", "fixed", "both") for v in vals):
        raise BenchError(f"--compare global values must be stereo, fixed or both, got {vals}")
    return key, vals


def _arm_args(args, key: str | None, value: str | None):  # noqa: ANN001, ANN202
    """args with one setting replaced for a compare arm (a node parameter is appended as --param)."""
    arm = copy.copy(args)
    arm.param = list(args.param)
    if key is not None and value is not None:
        if key in COMPARE_KEYS:
            setattr(arm, COMPARE_KEYS[key], value)
        else:
            arm.param.append(f"{key}={value}")
    return arm


def run_figures(metrics: dict[str, Any], summary: dict[str, Any] | None) -> dict[str, Any]:
    """The per-run figures of a harvest from its report (metrics.json) and run summary (log/RUN/summary.json;
    None when missing): pooling.run_summary's, where the cycle went, achieved RTF, process and
    perception costs."""
    h = metrics.get("harvest", metrics)
    out = run_summary(metrics)
    timing = metrics.get("timing") or {}
    out["phase_breakdown_s"] = timing.get("groups_per_fruit_s") if timing.get("available") else None
    if summary is None:
        out["rtf"] = None
        return out
    out["rtf"] = summary.get("rtf")
    out["processes"] = summary.get("processes")  # peak RSS (MiB) and CPU s per node process
    out["perception"] = summary.get("perception")  # per-frame processing ms per perception node
    out["sim_duration_s"] = h.get("sim_duration_s")
    out["wall_s"] = summary.get("wall_s")
    return out


def _harvest(scenario: str, seed: int, args, extra: list[str], tag: str = "") -> dict[str, Any]:  # noqa: ANN001
    run_name = f"bench_{scenario}_s{seed}{'_' + tag if tag else ''}_{os.getpid()}"
    law = ["--controller", args.controller] if args.controller else []  # none: the scenario's default
    source = ["--global", args.global_source] if args.global_source else []
    realism = ["--realism", args.realism] if args.realism else []  # none: the scripts' default
    node_params = [a for spec in args.param for a in ("--param", spec)]
    # harvest.sh writes bags/RUN and log/RUN of its own checkout: the run root's.
    root = run_root()
    cmd = [str(root / "scripts" / "harvest.sh"), "--scenario", scenario, "--seed", str(seed), "--rtf",
           str(args.rtf), *law, *source, *realism, "--run", run_name, "--timeout", str(args.timeout), *extra,
           *node_params]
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
    if args.param:
        out["params"] = list(args.param)
    if not metrics_path.is_file():
        tail = (proc.stderr.strip().splitlines() or proc.stdout.strip().splitlines() or ["no output"])[-1]
        raise BenchError(f"{scenario} seed {seed}: no report ({tail})")
    m = json.loads(metrics_path.read_text())
    try:
        summary = json.loads((output_dir("log", run_name, root) / "summary.json").read_text())
    except (OSError, ValueError):
        summary = None
    out.update(run_figures(m, summary))
    out["completed"] = proc.returncode == 0
    return out


def _batch(args, extra: list[str], tag: str = "") -> dict[str, Any]:  # noqa: ANN001
    per_seed = [_harvest(args.scenario, args.seed + k, args, extra, tag) for k in range(args.seeds)]
    res = pooled(per_seed)
    res["per_seed"] = per_seed
    for k in ("controller", "global_source", "realism"):
        res[k] = per_seed[0].get(k)
    return res


def _rescore_run(r: dict[str, Any]) -> dict[str, Any]:
    from picker_eval.evaluate import evaluate  # noqa: PLC0415 - matplotlib only when re-scoring

    bag = output_dir("bags", str(r["run"]))
    if not bag.is_dir():
        raise BenchError(f"run {r['run']}: no bag {bag} to re-score")
    m = json.loads((evaluate(bag, quiet=True) / "metrics.json").read_text())
    return {**r, **{k: v for k, v in run_figures(m, None).items() if k != "rtf"}}


def rescore(doc: dict[str, Any]) -> dict[str, Any]:
    """An earlier batch's JSON with every run re-evaluated from its bag and the pooled figures redone."""
    out = {k: v for k, v in doc.items() if k not in ("wall_s", "machine")}
    per = doc.get("per_seed")
    if isinstance(per, dict) and "compare" in doc:
        values = doc["compare"]["values"]
        arms = [[_rescore_run(r) for r in per[v]] for v in values]
        out["compare"] = {"key": doc["compare"]["key"], "values": values, **compare(arms[0], arms[1])}
        out["per_seed"] = {values[0]: arms[0], values[1]: arms[1]}
    elif isinstance(per, list) and per:
        runs = [_rescore_run(r) for r in per]
        out.update(pooled(runs))
        out["per_seed"] = runs
    elif doc.get("run"):
        out.update(pooled([_rescore_run(doc)]))
    else:
        raise BenchError("the results file holds no runs to re-score")
    if isinstance(doc.get("lab_hanger"), list):
        out["lab_hanger"] = [_rescore_run(r) for r in doc["lab_hanger"]]
    out["rescored"] = True
    return out


def _body(args) -> dict[str, Any]:  # noqa: ANN001
    if args.rescore is not None:
        try:
            return rescore(json.loads(args.rescore.read_text()))
        except (OSError, ValueError) as exc:
            raise BenchError(f"--rescore {args.rescore}: {exc}") from None
    if not 1 <= args.seeds <= 100:
        raise BenchError(f"--seeds must be in [1, 100], got {args.seeds}")
    cmp = parse_compare(args.compare) if args.compare else None
    extra = [] if args.aisles is None else ["--aisles", str(args.aisles)]
    if args.aisle_length is not None:
        extra += ["--aisle-length", str(args.aisle_length)]
    for kv in args.set:
        extra += ["--set", kv]
    res: dict[str, Any] = {"scenario": args.scenario, "controller": args.controller,
                           "global_source": args.global_source, "realism": args.realism, "rtf_target": args.rtf}
    if args.param:
        res["params"] = list(args.param)
    if cmp is not None:
        key, values = cmp
        arms = [_arm_args(args, key, v) for v in values]
        tags = [re.sub(r"[^A-Za-z0-9]+", "", v)[:16] or f"arm{i}" for i, v in enumerate(values)]
        runs: list[list[dict[str, Any]]] = [[], []]
        for k in range(args.seeds):  # A, B per seed: a batch cut short still holds pairs
            for i in (0, 1):
                runs[i].append(_harvest(args.scenario, args.seed + k, arms[i], extra, tags[i]))
        try:
            res["compare"] = {"key": key, "values": values, **compare(runs[0], runs[1])}
        except PoolingError as exc:
            raise BenchError(str(exc)) from None
        res["per_seed"] = {values[0]: runs[0], values[1]: runs[1]}
        return res
    if not args.lab_hanger_only:
        res.update(_batch(args, extra))
    if args.lab_hanger or args.lab_hanger_only:
        per = []
        for k in range(5):
            r = _harvest("lab_hanger", args.seed + k, args, ["--set", f"arrangement={k}"])
            r["arrangement"] = k
            per.append(r)
        res["lab_hanger"] = per
    return res


def results_dir(args) -> str:  # noqa: ANN001
    """results/DIR of a run without --out: the `bench.sh all` key of its configuration (harvest, citrus,
    citrus_fixed, lab_hanger) with _PROFILE for a realism profile, so that `bench.sh all --from-results`
    tabulates it; harvest_compare or harvest_custom for a comparison or changed settings."""
    if args.rescore is not None:
        return Path(args.rescore).resolve().parent.name
    if args.compare:
        return "harvest_compare"
    if args.set or args.param or args.aisles is not None or args.aisle_length is not None:
        return "harvest_custom"
    if args.lab_hanger_only:
        key = "lab_hanger"
    elif args.scenario == "citrus_tree":
        key = "citrus_fixed" if args.global_source == "fixed" else "citrus"
    elif args.scenario == "greenhouse_tomato" and not args.lab_hanger:
        key = "harvest"
    else:
        return f"harvest_{args.scenario}"
    return f"{key}_{args.realism}" if args.realism else key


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
    p.add_argument("--compare", default=None, metavar="KEY=A,B",
                   help="harvest the seeds under two values of KEY (controller, global, realism or NODE:NAME) "
                        "and report the paired difference second - first")
    p.add_argument("--rescore", type=Path, default=None, metavar="RESULTS_JSON",
                   help="harvest nothing: re-evaluate the bags of an earlier batch and pool them again")
    p.add_argument("--timeout", type=float, default=1800.0, help="wall seconds per harvest")
    p.add_argument("--lab-hanger", action="store_true", help="also Shi's Table 5 rig, 5 arrangements")
    p.add_argument("--lab-hanger-only", action="store_true", help="only Shi's Table 5 rig, 5 arrangements")
    return run("harvest", _body, p, argv, out_name=results_dir)


if __name__ == "__main__":
    raise SystemExit(main())
