"""The fleet report of one scripts/fleet.sh run: bags/RUN/ROBOT (each robot's bag) and bags/RUN/fleet (the
coordinator's /fleet/events) -> fruit per robot and per aisle, the hand-outs over time, fleet throughput,
idle time; bags/RUN/fleet_report.{json,png} and a summary (or one JSON line with --json).

Ground truth (each robot's sim/fruits and sim/events) is used for evaluation only. The robots' simulators
hold one world (world_sync): a fruit a robot took left its plant in that robot's world (`fruit_detached` in
its bag) and was removed from the others (`fruit_taken_elsewhere`); it was harvested when it reached that
robot's bin (`fruit_in_bin`). A fruit that left its plant in two worlds is a double pick.
Reach is judged against the greenhouse's aisle centre lines (every aisle, worked or not), so an aisle the
fleet left undone counts against the success rate. Times: each robot's own sim clock for its work and idle
time (all robots start at one wall moment, paced to the same real-time factor); the coordinator's clock
for the hand-out timeline. Fleet throughput: fruit in the bins per sim hour of the longest robot's work.
Usage: python -m picker_eval.fleet_report --run-dir bags/RUN --summary log/RUN/fleet_summary.json [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from picker_core.planning.fleet_layout import FleetLayout, FleetLayoutParams

from picker_eval.analysis.run_data import (
    STAGE_RIPE,
    BagAnalysisError,
    FruitTruth,
    RunData,
)

# A coarse reach for the fleet's per-aisle denominators: Shi eq. 7 pick box beside the aisle line with the
# lift's range (config/robot.yaml). The single-robot analysis judges reach by the arm's kinematics
# (analysis.reach); the fleet report does not yet.
REACH_LATERAL_M = (0.30, 0.50)
REACH_HEIGHT_M = (0.15 + 0.15, 0.15 + 1.2 + 0.45)
REACH_MARGIN_M = 0.05


@dataclass
class RobotRun:
    name: str
    data: RunData
    dead: dict[str, Any] | None = None  # fleet_run's record of its death (None: it lived)


@dataclass
class FleetInput:
    robots: list[RobotRun]
    events: list[dict[str, Any]]  # the coordinator's /fleet/events (t, kind, robot, lease, aisle, detail...)
    layout: FleetLayout
    meta: dict[str, Any] = field(default_factory=dict)


def _robot_span(run: RobotRun) -> tuple[float, float]:
    """(start, end) of a robot's work on its own clock: its first status out of idle to its first `done`
    (a dead robot: its last status)."""
    st = run.data.statuses
    active = [t for t, s in st if s.get("phase") not in (None, "idle")]
    if not active:
        return (math.nan, math.nan)
    done = [t for t, s in st if s.get("phase") == "done"]
    return active[0], done[0] if done else st[-1][0]


def _reachable(layout: FleetLayout, x: float, y: float, z: float) -> bool:
    lat = min(abs(y - c) for c in layout.centres_y)
    lo, hi = layout.planted
    return (REACH_LATERAL_M[0] - REACH_MARGIN_M <= lat <= REACH_LATERAL_M[1] + REACH_MARGIN_M
            and REACH_HEIGHT_M[0] <= z <= REACH_HEIGHT_M[1] and lo - REACH_MARGIN_M <= x <= hi + REACH_MARGIN_M)


def fleet_figures(fin: FleetInput) -> dict[str, Any]:
    """Every figure of the report (JSON-serialisable)."""
    truth: dict[str, FruitTruth] = {}
    for r in fin.robots:
        for fid, f in r.data.truth_first.items():
            truth.setdefault(fid, f)
    taken: dict[str, list[str]] = defaultdict(list)  # fruit -> robots in whose world it left its plant
    in_bin: dict[str, list[str]] = defaultdict(list)
    conflicts = 0
    for r in fin.robots:
        for _t, kind, fid, _d in r.data.events:
            if kind == "fruit_detached" and r.name not in taken[fid]:
                taken[fid].append(r.name)
            elif kind == "fruit_in_bin" and r.name not in in_bin[fid]:
                in_bin[fid].append(r.name)
            elif kind == "fruit_conflict":
                conflicts += 1
    lay = fin.layout
    ripe_reach = {fid for fid, f in truth.items()
                  if f.stage == STAGE_RIPE and _reachable(lay, *(float(v) for v in f.position))}
    harvested = {fid for fid, rs in in_bin.items() if rs}
    double = sorted(fid for fid, rs in taken.items() if len(rs) > 1)
    unripe = sorted(fid for fid, rs in taken.items() if rs and fid in truth and truth[fid].stage != STAGE_RIPE)
    spans = {r.name: _robot_span(r) for r in fin.robots}
    works = {n: b - a for n, (a, b) in spans.items() if math.isfinite(a) and math.isfinite(b)}
    makespan = max(works.values()) if works else math.nan
    # Aisles: the fruit each owns (the work bands' partition), who harvested them.
    per_aisle: dict[int, dict[str, Any]] = {k: {"ripe_reachable": 0, "harvested": 0, "by_robot": defaultdict(int)}
                                            for k in range(lay.aisles)}
    for fid in sorted(ripe_reach):
        per_aisle[lay.owner(float(truth[fid].position[1]))]["ripe_reachable"] += 1
    for fid in sorted(harvested):
        if fid not in truth:
            continue
        a = per_aisle[lay.owner(float(truth[fid].position[1]))]
        a["harvested"] += 1
        for rn in in_bin[fid]:
            a["by_robot"][rn] += 1
    leases = _leases(fin.events)
    for k, a in per_aisle.items():
        a["by_robot"] = dict(a["by_robot"])
        a["leases"] = [le for le in leases if le["aisle"] == k]
    finished = next((e for e in fin.events if e.get("kind") == "finished"), None)
    harvested_aisles = list(finished.get("aisles_harvested", [])) if finished else []
    handovers = [le for le in leases if le.get("handover")]
    per_robot: dict[str, Any] = {}
    for r in fin.robots:
        st = r.data.statuses[-1][1] if r.data.statuses else {}
        wait = float((st.get("phase_time_s") or {}).get("wait", 0.0))
        work = works.get(r.name, math.nan)
        after = makespan - work if math.isfinite(makespan) and math.isfinite(work) else math.nan
        per_robot[r.name] = {
            "picked": sum(1 for rs in in_bin.values() if r.name in rs),
            "aisles": [le["aisle"] for le in leases if le["robot"] == r.name],
            "work_s": work, "wait_s": wait, "after_done_s": after,
            "idle_s": wait + after if math.isfinite(after) else math.nan,
            "dead": r.dead is not None, "death": r.dead,
            "failed_by_reason": st.get("failed_by_reason", {}),
        }
    n_harv = len(harvested)
    return {
        "robots": len(fin.robots),
        "aisles_total": lay.aisles,
        "aisles_harvested": len(harvested_aisles),
        "aisles_harvested_ids": harvested_aisles,
        "double_picks": len(double) + conflicts,
        "double_pick_ids": double,
        "fruit_conflicts": conflicts,
        "success_rate": len(ripe_reach & harvested) / len(ripe_reach) if ripe_reach else None,
        "fruits_ripe_reachable": len(ripe_reach),
        "harvested": n_harv,
        "harvested_ripe_reachable": len(ripe_reach & harvested),
        "unripe_picked": len(unripe),
        "unripe_picked_ids": unripe,
        "makespan_sim_s": makespan,
        "fruit_per_hour": n_harv / (makespan / 3600.0) if makespan and math.isfinite(makespan) else None,
        "reassignments": len(handovers),
        "revoked": sum(1 for e in fin.events if e.get("kind") == "revoked"),
        "per_robot": per_robot,
        "per_aisle": {str(k): v for k, v in per_aisle.items()},
        "leases": leases,
        "meta": fin.meta,
    }


def _leases(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per lease from the coordinator's events: robot, aisle, segment, hand-out and end times."""
    rows: dict[str, dict[str, Any]] = {}
    t0 = min((float(e["t"]) for e in events if e.get("kind") == "handout"), default=0.0)
    for e in sorted(events, key=lambda e: float(e["t"])):
        kind, lid = e.get("kind"), e.get("lease", "")
        if kind == "handout":
            rows[lid] = {"lease": lid, "robot": e["robot"], "aisle": e["aisle"], "x_from": e.get("x_from"),
                         "x_to": e.get("x_to"), "direction": e.get("direction"), "handover": bool(e.get("handover")),
                         "t_handout_s": float(e["t"]) - t0, "robot_t_handout_s": e.get("robot_t"),
                         "t_end_s": None, "end": "active"}
        elif kind in ("done", "revoked") and lid in rows:
            rows[lid]["t_end_s"] = float(e["t"]) - t0
            rows[lid]["end"] = kind if kind == "done" else f"revoked ({e.get('why', '?')})"
            if kind == "revoked":
                rows[lid]["left"] = [e.get("x_from"), e.get("x_to")] if "x_from" in e else None
    return list(rows.values())


# ------------------------------------------------------------------------------------------------- bags


def read_fleet_events(bag: Path) -> list[dict[str, Any]]:
    """/fleet/events of the fleet bag (the coordinator's clock)."""
    from rosbags.highlevel import AnyReader

    out: list[dict[str, Any]] = []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/fleet/events"]
        for conn, _log_ns, raw in reader.messages(connections=conns):
            m: Any = reader.deserialize(raw, conn.msgtype)
            try:
                detail = json.loads(m.detail) if m.detail else {}
            except ValueError:
                detail = {"text": m.detail}
            out.append({"t": m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, "kind": m.kind, "robot": m.robot,
                        "lease": m.lease, "aisle": m.aisle, **detail})
    return out


def load(run_dir: Path, summary: dict[str, Any]) -> FleetInput:
    from picker_eval.analysis import read_run

    meta = dict(summary.get("meta") or {})
    layout = FleetLayout(FleetLayoutParams(aisle_centres_y=tuple(meta["aisle_centres_y"]),
                                           aisle_x_range=tuple(meta["aisle_x_range"])))
    dead = summary.get("dead") or {}
    robots = []
    for name in summary["robots"]:
        bag = run_dir / name
        if not (bag / "metadata.yaml").exists():
            raise BagAnalysisError(f"{bag}: no readable bag (recover it with scripts/bag_recover.sh)")
        robots.append(RobotRun(name, read_run(bag, namespace=name), dead.get(name)))
    fleet_bag = run_dir / "fleet"
    events = read_fleet_events(fleet_bag) if (fleet_bag / "metadata.yaml").exists() else []
    if not events:  # the fleet bag missed them: fleet_run's copy (the same messages)
        events = list(summary.get("events") or [])
    meta.update(completed=summary.get("completed"), rtf_achieved=summary.get("rtf"))
    return FleetInput(robots, events, layout, meta)


def plot(fig_doc: dict[str, Any], out: Path) -> None:
    """Hand-outs over time: one row per robot, one bar per lease (coordinator seconds), labelled by aisle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robots = sorted(fig_doc["per_robot"])
    fig, ax = plt.subplots(figsize=(9, 1.2 + 0.6 * len(robots)))
    end = max([le["t_end_s"] or 0.0 for le in fig_doc["leases"]] + [1.0])
    for le in fig_doc["leases"]:
        y = robots.index(le["robot"])
        t1 = le["t_end_s"] if le["t_end_s"] is not None else end
        colour = "tab:orange" if le["handover"] else ("tab:red" if le["end"].startswith("revoked") else "tab:green")
        ax.barh(y, t1 - le["t_handout_s"], left=le["t_handout_s"], color=colour, edgecolor="black")
        ax.text(le["t_handout_s"] + 0.5, y, f"aisle {le['aisle']}", va="center", fontsize=8)
    ax.set_yticks(range(len(robots)), robots)
    ax.set_xlabel("coordinator time since the first hand-out (s, wall)")
    ax.set_title("aisle hand-outs (green done, red revoked, orange hand-over)")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def _text(doc: dict[str, Any]) -> str:
    def f(v: Any, fmt: str = "{:.3f}") -> str:
        return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)

    lines = [f"fleet: {doc['robots']} robot(s), {doc['aisles_harvested']}/{doc['aisles_total']} aisles harvested, "
             f"success {f(doc['success_rate'])} ({doc['harvested_ripe_reachable']}/{doc['fruits_ripe_reachable']} "
             f"ripe in reach), unripe {doc['unripe_picked']}, double picks {doc['double_picks']}",
             f"  throughput {f(doc['fruit_per_hour'], '{:.1f}')} fruit per sim hour over "
             f"{f(doc['makespan_sim_s'], '{:.0f}')} sim s, reassignments {doc['reassignments']}"]
    for name, r in sorted(doc["per_robot"].items()):
        lines.append(f"  {name}: {r['picked']} fruit, aisles {r['aisles']}, work {f(r['work_s'], '{:.0f}')} s, "
                     f"idle {f(r['idle_s'], '{:.0f}')} s (waiting {f(r['wait_s'], '{:.0f}')} s, after done "
                     f"{f(r['after_done_s'], '{:.0f}')} s)" + (" DEAD: " + r["death"]["why"] if r["dead"] else ""))
    for k, a in sorted(doc["per_aisle"].items(), key=lambda kv: int(kv[0])):
        segs = ", ".join(f"{le['robot']} x {le['x_from']}..{le['x_to']} {le['end']}"
                         + (" (hand-over)" if le["handover"] else "") for le in a["leases"])
        lines.append(f"  aisle {k}: {a['harvested']}/{a['ripe_reachable']} by {a['by_robot']}; {segs}")
    return "\n".join(lines)


def _json_safe(o: Any) -> Any:
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {str(k): _json_safe(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_json_safe(v) for v in o]
    return o


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="fleet_report")
    p.add_argument("--run-dir", type=Path, required=True, help="bags/RUN (ROBOT/ and fleet/ bags)")
    p.add_argument("--summary", type=Path, required=True, help="fleet_run's summary (log/RUN/fleet_summary.json)")
    p.add_argument("--json", action="store_true", help="print one line of figures")
    a = p.parse_args(argv)
    try:
        summary = json.loads(a.summary.read_text())
        doc = _json_safe(fleet_figures(load(a.run_dir, summary)))
    except (OSError, ValueError, KeyError, BagAnalysisError) as exc:
        print(f"fleet_report: {exc}", file=sys.stderr)
        return 2
    (a.run_dir / "fleet_report.json").write_text(json.dumps(doc, indent=1) + "\n")
    try:
        plot(doc, a.run_dir / "fleet_report.png")
    except Exception as exc:  # noqa: BLE001 - the figures stand without the picture
        print(f"fleet_report: no plot ({exc})", file=sys.stderr)
    if a.json:
        keys = ("robots", "aisles_total", "aisles_harvested", "double_picks", "success_rate", "unripe_picked",
                "fruit_per_hour", "reassignments", "makespan_sim_s", "fruits_ripe_reachable", "harvested")
        line = {k: doc[k] for k in keys}
        line["per_robot"] = {n: {k: r[k] for k in ("picked", "aisles", "work_s", "idle_s", "wait_s", "dead")}
                             for n, r in doc["per_robot"].items()}
        line["rtf"] = doc["meta"].get("rtf")
        line["hosts"] = doc["meta"].get("hosts")
        print(json.dumps(line))
    else:
        print(_text(doc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
