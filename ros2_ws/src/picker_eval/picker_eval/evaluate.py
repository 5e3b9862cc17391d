"""`scripts/evaluate.sh BAG [--quiet]`: offline report of a recorded run into BAG/report/.

metrics.json (picker_eval.analysis.analyse), PNG plots (matplotlib Agg) and report.html:
per-fruit timeline with phases, outcomes and reasons, cycle times, servo error curves and image-space
trajectories (as Mehta Figs. 3-5), ranging error against truth, ripeness confusion matrices, chassis path
on the greenhouse map. Bad input (corrupt/truncated bag): one line on stderr, exit code 2, and an
existing report is left as it was (the new one is built in a temporary directory and swapped in whole).
"""

from __future__ import annotations

import argparse
import html
import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from picker_bag.reader import BagReadError, read_info

from picker_eval.analysis import STAGE_NAMES, BagAnalysisError, RunData, analyse, ranging, read_run, servo_curves

# A progress bar appears only for reads that take longer than this (s).
_PROGRESS_AFTER_S = 2.0
_PHASE_COLORS = {
    "pre_position": "#9e9e9e",
    "rotation": "#7e57c2",
    "servo": "#1e88e5",
    "approach": "#1e88e5",
    "grasp": "#43a047",
    "detach": "#fb8c00",
    "store": "#8d6e63",
    "release": "#00acc1",
    "retreat": "#bdbdbd",
}


class _Progress:
    def __init__(self, quiet: bool) -> None:
        self.t0 = time.monotonic()
        self.quiet = quiet
        self.shown = False

    def __call__(self, done: int, total: int) -> None:
        if self.quiet or (time.monotonic() - self.t0 < _PROGRESS_AFTER_S and not self.shown):
            return
        frac = done / total if total else 1.0
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\revaluate: reading [{bar:<30}] {100 * frac:5.1f}% ({done}/{total} messages)")
        self.shown = True
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _json_default(o: Any) -> Any:
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _clean(o: Any) -> Any:
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, np.generic):
        return _clean(o.item())
    return o


# ----------------------------------------------------------------------------------------------- plots


def _plots(data: RunData, metrics: dict[str, Any], out: Path) -> list[tuple[str, str]]:
    """Write the PNGs; returns (file name, caption) of those that have data."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made: list[tuple[str, str]] = []

    def save(fig: Any, name: str, caption: str) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=90)
        plt.close(fig)
        made.append((name, caption))

    fruits = metrics["fruits"]
    if fruits:
        ids = sorted(
            fruits, key=lambda k: fruits[k]["start_s"] if math.isfinite(fruits[k]["start_s"]) else 1e18
        )
        fig, ax = plt.subplots(figsize=(10, max(2.5, 0.35 * len(ids) + 1)))
        for row, fid in enumerate(ids):
            tl = fruits[fid]
            for ph in tl["phases"]:
                ax.barh(row, max(ph["end_s"] - ph["start_s"], 0.05), left=ph["start_s"], height=0.6,
                        color=_PHASE_COLORS.get(ph["phase"], "#607d8b"))  # fmt: skip
            for ev in tl["events"]:
                ax.plot(ev["t_s"], row, marker="|", color="k", markersize=12)
            mark = "OK" if tl["outcome"] == "picked" else "x " + tl["reason"][:28]
            ax.text(
                tl["end_s"] if math.isfinite(tl["end_s"]) else 0, row, "  " + mark, va="center", fontsize=7
            )
        ax.set_yticks(range(len(ids)), ids, fontsize=7)
        lo, hi = ax.get_xlim()
        ax.set_xlim(lo, hi + 0.25 * (hi - lo))  # room for the outcome labels
        ax.set_xlabel("time (s)")
        ax.set_title("Per-fruit timeline (bars: servo phases; ticks: sim events)")
        handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in _PHASE_COLORS.values()]
        ax.legend(handles, list(_PHASE_COLORS), fontsize=6, ncol=5, loc="lower right")
        save(fig, "timeline.png", "Per-fruit timeline: servo phases, sim events, outcome and reason.")

    cyc = metrics["cycle_times"]
    if cyc.get("n"):
        fig, ax = plt.subplots(figsize=(7, 3))
        ax.bar(range(1, cyc["n"] + 1), cyc["cycles_s"], color="#43a047")
        ax.axhline(cyc["mean_s"], color="k", ls="--", label=f"mean {cyc['mean_s']:.2f} s")
        ax.axhline(20.06, color="r", ls=":", label="Shi 2020: 20.06 s")
        ax.set_xlabel("picked fruit #")
        ax.set_ylabel("cycle (s, incl. driving)")
        ax.legend(fontsize=8)
        save(fig, "cycle_times.png", "Cycle time per picked fruit (time between fruits landing in the bin).")

    curves = servo_curves(data)
    if curves:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for fid, c in curves.items():
            axes[0].plot(c["t"], c["pixel_error"], lw=1, label=fid)
            axes[1].plot(c["e_u"], c["e_v"], lw=1)
            axes[1].plot(c["e_u"][:1], c["e_v"][:1], "o", ms=3, color="k")
        axes[0].set_xlabel("time since servo start (s)")
        axes[0].set_ylabel("image error norm (px)")
        axes[0].set_yscale("symlog", linthresh=1.0)
        axes[0].set_title("Servo error (cf. Mehta Fig. 3-4)")
        if len(curves) <= 12:
            axes[0].legend(fontsize=6)
        axes[1].set_xlabel("e_u (px)")
        axes[1].set_ylabel("e_v (px)")
        axes[1].invert_yaxis()
        axes[1].set_title("Image-space trajectory of the target (cf. Mehta Fig. 5); o = start")
        axes[1].axhline(0, color="#bbb", lw=0.5)
        axes[1].axvline(0, color="#bbb", lw=0.5)
        save(fig, "servo.png", "Servo error curves and image-space trajectories, one line per fruit.")

    rang = ranging(data)
    if rang.get("available") and rang["sources"]:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for source, res in rang["sources"].items():
            s = res["samples"]
            if not s:
                continue
            axes[0].scatter([r["range_m"] for r in s], [r["error_cm"] for r in s], s=6, label=source)
            axes[1].hist([r["error_cm"] for r in s], bins=30, alpha=0.6, label=source)
        axes[0].set_xlabel("estimated range from the estimate's frame origin (m)")
        axes[0].set_ylabel("|estimate - truth| (cm)")
        axes[0].set_title("Ranging error vs range")
        axes[0].legend(fontsize=8)
        axes[1].set_xlabel("|estimate - truth| (cm)")
        axes[1].set_title("Ranging error distribution")
        save(fig, "ranging.png", "Ranging error against ground truth (estimates matched within 10 cm).")

    conf = metrics["ripeness_confusion"]
    if conf:
        fig, axes = plt.subplots(1, len(conf), figsize=(4.2 * len(conf), 3.8), squeeze=False)
        for ax, (source, c) in zip(axes[0], conf.items()):
            m = np.array(c["matrix"])
            ax.imshow(m, cmap="Greens")
            for i in range(3):
                for j in range(3):
                    ax.text(j, i, str(m[i, j]), ha="center", va="center")
            ax.set_xticks(range(3), STAGE_NAMES)
            ax.set_yticks(range(3), STAGE_NAMES)
            ax.set_xlabel("estimated")
            ax.set_ylabel("truth")
            acc = c["accuracy"]
            ax.set_title(f"{source}: accuracy {acc:.3f}" if acc is not None else source)
        save(fig, "confusion.png", "Ripeness confusion matrices (one vote per matched estimate).")

    if data.odom or data.truth_first:
        fig, ax = plt.subplots(figsize=(10, 5))
        colors = {"attached": "#e53935", "in_bin": "#43a047", "dropped": "#000000", "grasped": "#fb8c00",
                  "detached": "#fb8c00", "unknown": "#9e9e9e"}  # fmt: skip
        for f in data.truth_first.values():
            last = data.truth_last.get(f.id, f)
            state = {1: "attached", 2: "grasped", 3: "detached", 4: "in_bin", 5: "dropped"}.get(
                last.state, "unknown"
            )
            marker = "o" if f.stage == 2 else "s"
            ax.scatter(f.position[0], f.position[1], s=18, marker=marker, color=colors[state],
                       facecolors="none" if f.stage != 2 else colors[state])  # fmt: skip
        if data.path_xy:
            p = np.array(data.path_xy)
            ax.plot(p[:, 0], p[:, 1], "--", color="#90a4ae", lw=1, label="planned path")
        if data.odom:
            o = np.array([(x, y) for _t, x, y, _yaw in data.odom])
            ax.plot(o[:, 0], o[:, 1], color="#1e88e5", lw=1.5, label="chassis (odom)")
        if data.stops:
            s = np.array([(x, y) for _t, x, y in data.stops])
            ax.scatter(s[:, 0], s[:, 1], marker="x", color="#6a1b9a", s=30, label="stop points")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title("Chassis path on the map; fruit: filled = ripe, open = unripe; "
                     "red attached, green in bin, black dropped", fontsize=9)  # fmt: skip
        ax.legend(fontsize=8, loc="best")
        save(fig, "map.png", "Chassis path and fruit on the greenhouse map (truth positions, final states).")
    return made


# ------------------------------------------------------------------------------------------------ html


def _table(rows: list[list[Any]], header: list[str]) -> str:
    def cell(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.3f}" if math.isfinite(v) else "n/a"
        return html.escape("n/a" if v is None else str(v))

    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{cell(v)}</td>" for v in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _html(bag: Path, metrics: dict[str, Any], plots: list[tuple[str, str]]) -> str:
    h = metrics["harvest"]
    summary = _table(
        [[k, v] for k, v in h.items() if not isinstance(v, (list, dict))]
        + [["failed_by_reason", json.dumps(h.get("failed_by_reason", {}))]],
        ["metric", "value"],
    )
    fruits = metrics["fruits"]
    fruit_rows = [
        [fid, tl["truth_stage"], tl["outcome"], tl["reason"], tl["start_s"], tl["end_s"],
         " > ".join(p["phase"] for p in tl["phases"]), tl["final_state"]]
        for fid, tl in sorted(fruits.items())
    ]  # fmt: skip
    fruit_table = _table(
        fruit_rows, ["fruit", "stage", "outcome", "reason", "start (s)", "end (s)", "phases", "final"]
    )
    rang_rows = []
    for source, r in (metrics["ranging"] if isinstance(metrics["ranging"], dict) else {}).items():
        if isinstance(r, dict) and "error_cm" in r:
            e = r["error_cm"]
            rang_rows.append(
                [source, r["estimates"], r["matched"], e["mean"], e["median"], e["p90"], e["max"]]
            )
    rang_table = _table(
        rang_rows, ["source", "estimates", "matched", "mean cm", "median cm", "p90 cm", "max cm"]
    )
    absent = [k for k, v in metrics["present"].items() if not v]
    imgs = "".join(
        f'<figure><img src="{n}" alt="{html.escape(c)}"><figcaption>{html.escape(c)}</figcaption></figure>'
        for n, c in plots
    )
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>Run report: {html.escape(bag.name)}</title>
<style>body{{font-family:sans-serif;max-width:1150px;margin:auto;padding:1em}}
table{{border-collapse:collapse;margin:0.5em 0}}td,th{{border:1px solid #ccc;padding:2px 6px;font-size:13px}}
img{{max-width:100%}}figure{{margin:1em 0}}figcaption{{font-size:13px;color:#555}}</style></head><body>
<h1>Run report: {html.escape(bag.name)}</h1>
<p>Bag <code>{html.escape(str(bag))}</code>: {metrics["bag"]["messages"]} messages,
{metrics["bag"]["duration_s"]:.1f} s recorded.
Topics absent from the bag: {html.escape(", ".join(absent) or "none")}.
Ground truth (sim/fruits, sim/events) is used here for evaluation only.</p>
<h2>Harvest</h2>{summary}
<h2>Fruit</h2>{fruit_table}
<h2>Ranging against ground truth</h2>{rang_table}
<h2>Plots</h2>{imgs}
<p>Full numbers: <a href="metrics.json">metrics.json</a>.</p>
</body></html>
"""


# ------------------------------------------------------------------------------------------------- main


def evaluate(bag: Path, quiet: bool = False) -> Path:
    """Analyse `bag` and (atomically) replace BAG/report/. Raises BagReadError/BagAnalysisError."""
    read_info(bag)  # one clear error for missing/interrupted/corrupt bags before anything else
    try:
        data = read_run(bag, progress=_Progress(quiet))
    except BagReadError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags/zstd/struct errors while decoding: a corrupt bag
        raise BagAnalysisError(f"{bag}: corrupt or unreadable bag ({type(exc).__name__}: {exc})") from None
    metrics = _clean(analyse(data))
    report = bag / "report"
    tmp = Path(tempfile.mkdtemp(prefix=".report-", dir=bag))
    try:
        plots = _plots(data, metrics, tmp)
        metrics["plots"] = [n for n, _ in plots]
        (tmp / "metrics.json").write_text(json.dumps(metrics, indent=1, default=_json_default) + "\n")
        (tmp / "report.html").write_text(_html(bag, metrics, plots), encoding="utf-8")
        old = bag / ".report-old"
        if report.exists():
            if old.exists():
                shutil.rmtree(old)
            report.rename(old)
        tmp.rename(report)
        if old.exists():
            shutil.rmtree(old)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return report


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="evaluate.sh", description="Offline report of a recorded run.")
    p.add_argument("bag", type=Path, help="bag directory")
    p.add_argument("--quiet", action="store_true", help="no progress bar, only the result line")
    a = p.parse_args(argv)
    try:
        report = evaluate(a.bag, a.quiet)
    except (BagReadError, BagAnalysisError) as exc:
        print(f"evaluate: {exc}", file=sys.stderr)
        return 2
    m = json.loads((report / "metrics.json").read_text())
    h = m["harvest"]
    sr = h.get("success_rate")
    print(
        f"evaluate: {report / 'report.html'} (success {'n/a' if sr is None else f'{sr:.3f}'}, "
        f"picked {h.get('picked')}, unripe picked {h.get('unripe_picked')}, {len(m['plots'])} plots)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
