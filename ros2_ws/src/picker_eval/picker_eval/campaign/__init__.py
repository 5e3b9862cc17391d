"""Experiment campaigns: many seeded harvests (and the other benchmarks) on a Dask cluster, one table.

- `spec`: the campaign (cells x seeds, benchmarks) from YAML (config/campaigns/) or the command line;
  `jobs`: one job per cell-seed or benchmark;
- `task` (on a worker): one job exactly as scripts/harvest.sh or scripts/bench.sh runs it, under `runner`
  (its own process group, stopped when its worker dies or its deadline passes);
- `engine` (on the client): submits the jobs to an embedded LocalCluster or a `dask scheduler`, one per
  worker (resource `harvest=1`), retries a failed run once on another worker, shows progress;
- `store`: campaigns/NAME/results.jsonl as runs finish (`--resume`); `tables` and `plot`: the per-cell
  figures with their intervals and the paired differences; `bench_report`: bench all's RESULTS.md table;
- `cli`: scripts/campaign.sh.
"""
