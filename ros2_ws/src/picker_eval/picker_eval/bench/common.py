"""Shared plumbing of the benchmark modules: arguments, results directory, the final JSON line."""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from picker_eval.paths import RunRootError, output_dir


class BenchError(RuntimeError):
    """A benchmark could not run; printed as one line, exit code 1."""


def parser(name: str, description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=f"scripts/bench.sh {name}", description=description)
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    p.add_argument("--out", type=Path, default=None,
                   help=f"directory for plots and results (default results/{name} under the run root)")
    return p


def _clean(o: Any) -> Any:
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if hasattr(o, "item"):
        return _clean(o.item())
    return o


def machine() -> dict[str, Any]:
    return {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()}


def run(name: str, body: Callable[[argparse.Namespace], dict[str, Any]], p: argparse.ArgumentParser,
        argv: Sequence[str] | None = None) -> int:
    """Parse args, run body(args) -> results dict, write results/NAME/NAME.json, print the JSON line."""
    args = p.parse_args(argv)
    try:
        if args.out is None:
            args.out = output_dir("results", name)
    except RunRootError as exc:
        print(f"bench {name}: {exc}", file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    try:
        results = body(args)
    except (BenchError, RunRootError, FileNotFoundError, ValueError) as exc:
        print(f"bench {name}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"bench {name}: interrupted", file=sys.stderr)
        return 130
    results = _clean(results)
    results.setdefault("seed", args.seed)
    results["wall_s"] = round(time.monotonic() - t0, 2)
    results["machine"] = machine()
    (args.out / f"{name}.json").write_text(json.dumps(results, indent=2) + "\n")
    if args.json:
        print(json.dumps(results))
    else:
        print(json.dumps(results, indent=2))
    return 0
