"""scripts/campaign.sh: run a campaign from a spec file or a command-line matrix, print its table.

    scripts/campaign.sh SPEC.yaml|NAME [--scheduler tcp://HOST:8786] [--workers N] [--resume] [--json] ...
    scripts/campaign.sh --scenario lab_box --controller shi_p,mehta_tsmc --seed 7 --seeds 2 --json

NAME is a spec under config/campaigns/ (e.g. greenhouse_controllers). With --json the last line of stdout is
one JSON object: campaign, runs, runs_completed, runs_failed, wall_s, cells (each with its settings,
success_rate, success_ci95, mean_cycle_s, mean_cycle_ci95, runs...), paired (the paired differences).
Exit code 0 when every run completed, 1 when some failed or the cluster was lost, 2 on a bad spec.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from picker_core.resources import ResourceError, config_file

from picker_eval.paths import RunRootError, output_dir, run_root

from .engine import EngineError
from .spec import Overrides, Spec, SpecError, from_argv, load
from .store import StoreError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="scripts/campaign.sh", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", nargs="?", help="spec file, or the name of one under config/campaigns/")
    g = p.add_argument_group("cluster")
    g.add_argument("--scheduler", default=None, help="a Dask scheduler, tcp://HOST:8786 (default: embedded cluster)")
    g.add_argument("--workers", type=int, default=None, help="workers of the embedded cluster (default: cores / 2)")
    g.add_argument("--worker-wait", type=float, default=600.0,
                   help="seconds without any worker offering harvest=1 before waiting runs fail (default 600)")
    g = p.add_argument_group("campaign")
    g.add_argument("--resume", action="store_true", help="skip runs already completed in campaigns/NAME/")
    g.add_argument("--name", default=None, help="campaign name (default: the spec's, or one made from the matrix)")
    g.add_argument("--seed", type=int, default=None, help="first seed (overrides the spec's)")
    g.add_argument("--seeds", type=int, default=None, help="seeds per cell (overrides the spec's)")
    g.add_argument("--timeout", type=float, default=None, help="wall seconds per harvest (default 1800)")
    g.add_argument("--only", nargs="+", default=(), metavar="KEY", help="only these cells/benchmark groups")
    g.add_argument("--collect-bags", action="store_true", help="copy every bag from its worker to the client")
    g.add_argument("--out", type=Path, default=None, help="campaigns directory (default campaigns/ of the run root)")
    g.add_argument("--json", action="store_true", help="print one JSON object as the last line of stdout")
    g = p.add_argument_group("command-line matrix (instead of a spec; comma-separated values make axes)")
    g.add_argument("--scenario", default=None)
    g.add_argument("--controller", default=None)
    g.add_argument("--global", dest="global_source", default=None)
    g.add_argument("--realism", default=None)
    g.add_argument("--rtf", default=None)
    g.add_argument("--set", action="append", default=[], metavar="PARAM=VALUE", help="for every cell (repeatable)")
    g.add_argument("--param", action="append", default=[], metavar="NODE:NAME=VALUE",
                   help="for every cell (repeatable)")
    return p


def _spec(args: argparse.Namespace) -> Spec:
    ov = Overrides(name=args.name, seed=args.seed, seeds=args.seeds, timeout_s=args.timeout,
                   collect_bags=args.collect_bags, only=tuple(args.only))
    matrix_given = any(v for v in (args.scenario, args.controller, args.global_source, args.realism, args.rtf))
    if args.spec and (matrix_given or args.set or args.param):
        raise SpecError("give a spec or a command-line matrix (--scenario ...), not both")
    if args.spec:
        path = Path(args.spec)
        if not path.is_file():
            try:
                path = config_file(f"campaigns/{args.spec}.yaml")
            except ResourceError as exc:
                raise SpecError(f"no spec file {args.spec} and no config/campaigns/{args.spec}.yaml") from exc
        return load(path, ov)
    if not args.scenario:
        raise SpecError("no spec file and no --scenario: nothing to run (try --help)")
    axes = {"controller": args.controller, "global": args.global_source, "realism": args.realism, "rtf": args.rtf}
    return from_argv(args.scenario, axes, args.set, args.param, ov)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    try:
        spec = _spec(args)
        root = run_root()
        out = args.out if args.out is not None else output_dir("campaigns", root=root)
        from .run import run_campaign

        doc = run_campaign(spec, root=root, out=out, scheduler=args.scheduler, workers=args.workers,
                           resume=args.resume, worker_wait_s=args.worker_wait, log=log)
    except (SpecError, StoreError, RunRootError) as exc:
        log(f"campaign: {exc}")
        return 2
    except EngineError as exc:
        log(f"campaign: {exc}")
        return 1
    except KeyboardInterrupt:
        log("campaign: interrupted (finished runs are in results.jsonl: --resume continues)")
        return 130
    md = doc.pop("markdown")
    print(md, file=sys.stderr if args.json else sys.stdout, flush=True)
    log(f"campaign: results {doc['results']}, table {doc['table']}" + (f", plot {doc['plot']}" if doc["plot"] else ""))
    if args.json:
        print(json.dumps(doc), flush=True)
    return 0 if doc["runs_completed"] == doc["runs"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
