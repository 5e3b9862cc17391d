"""The unit of work of a campaign: one job per cell-seed (a harvest) or per listed benchmark, in spec order.

A job's `run_id` is stable across invocations of the same spec (`CELL/sSEED`, `bench/KEY`): it is what
results.jsonl is keyed on, so `--resume` knows what is done. Each attempt gets its own harvest run name
(bags/NAME and log/NAME on the worker), so a rerun never writes into a lost attempt's directories.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .spec import Spec, slug

# Wall seconds a job may take beyond its harvest timeout: setup.sh, graph start-up, evaluating the bag.
OVERHEAD_S = 600.0


@dataclass(frozen=True)
class Job:
    run_id: str
    kind: str  # "harvest" | "bench"
    cell: str  # the cell key, or the benchmark key
    seed: int
    settings: dict[str, Any]  # what defines the run (compared on --resume)
    argv: tuple[str, ...]  # harvest.sh arguments without --run/--timeout, or the benchmark module's
    order: int  # spec order: earlier jobs are started first

    def run_name(self, campaign: str, attempt: int) -> str:
        """The harvest run name of `attempt` (1-based): bags/NAME, log/NAME on the worker."""
        return slug(f"camp_{campaign}_{self.cell}_s{self.seed}_a{attempt}")[:150]

    def payload(self, spec: Spec, attempt: int, root: str) -> dict[str, Any]:
        """What the worker needs to run this job (plain data: it crosses the network)."""
        p: dict[str, Any] = {"kind": self.kind, "run_id": self.run_id, "campaign": spec.name, "attempt": attempt,
                             "root": root, "timeout_s": spec.timeout_s, "deadline_s": spec.timeout_s + OVERHEAD_S,
                             "name": self.run_name(spec.name, attempt)}
        if self.kind == "harvest":
            p["argv"] = [*self.argv, "--timeout", f"{spec.timeout_s:g}"]
        else:
            p["module"] = self.settings["module"]
            p["key"] = self.cell
            p["argv"] = list(self.argv)
        return p


def expand(spec: Spec) -> list[Job]:
    """Every job of the spec: benchmarks first (as `bench.sh all` ran them), then each cell's seeds."""
    out: list[Job] = []
    for b in spec.benchmarks:
        out.append(Job(f"bench/{b.key}", "bench", b.key, spec.seed,
                       {"module": b.module, "args": list(b.args), "seed": spec.seed},
                       ("--seed", str(spec.seed), *b.args), len(out)))
    for c in spec.cells:
        for s in c.seeds:
            out.append(Job(f"{c.key}/s{s}", "harvest", c.key, s, c.settings.as_dict(),
                           tuple(c.settings.harvest_args(s)), len(out)))
    return out
