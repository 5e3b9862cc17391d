"""`scripts/bench.sh record [--seed N] [--json] [--duration S]`: does the recorder lose messages?

Starts the recorder (its own process, all topics) and the synthetic load (`bench.load_publisher`: 640x480
rgb8 images at 30 Hz, /tf and joint_states at 100 Hz, ...) on a private DDS domain, stops the recorder
with SIGINT and compares per topic: published (counted by the publisher) vs recorded (read back from the
bag). Keys: `lost_messages` (sum over topics of published - recorded, goal 0), `topics`, `messages`,
`recorder_cpu_pct` (recorder process CPU over the load window, % of one core), `doctor_ok`
(`pymcap-cli doctor` passes and the bag reads back with rosbags and mcap_ros2), plus per-topic counts,
`bag_mib`, `compression_ratio`, `max_backlog_mib`.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from picker_eval.bench.common import BenchError, parser, run
from picker_eval.domain import claim_domain, ros_env

_CLK_TCK = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _CLK_TCK


def _wait_file_line(path: Path, needle: str, timeout: float, proc: subprocess.Popen[bytes]) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and needle in path.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            raise BenchError(f"recorder exited early: {path.read_text(errors='replace').strip()[-300:]}")
        time.sleep(0.05)
    raise BenchError(f"recorder did not start within {timeout} s")


def check_bag(bag: Path) -> dict[str, Any]:
    """Independent read-back: pymcap-cli doctor, rosbags (all messages deserialised), mcap_ros2 decoding."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    mcap_file = next(bag.glob("*.mcap"))
    doctor = subprocess.run(
        [str(Path(sys.executable).with_name("pymcap-cli")), "doctor", str(mcap_file)],
        capture_output=True,
        text=True,
    )
    counts: dict[str, int] = {}
    rosbags_ok = True
    try:
        with AnyReader([bag]) as reader:
            for conn, _t, raw in reader.messages():
                reader.deserialize(raw, conn.msgtype)
                counts[conn.topic] = counts.get(conn.topic, 0) + 1
    except Exception as exc:  # noqa: BLE001 - any failure means "does not read back"
        rosbags_ok = False
        counts = {"error": str(exc)}  # type: ignore[dict-item]
    mcap_ok = True
    decoded = 0
    try:
        with open(mcap_file, "rb") as f:
            mreader = make_reader(f, decoder_factories=[DecoderFactory()])
            # rosidl's .msg grammar (mcap_ros2) cannot name action structures (`Pick_FeedbackMessage`).
            summary = mreader.get_summary()
            assert summary is not None, "no MCAP summary"
            topics = [
                c.topic
                for c in summary.channels.values()
                if "/action/" not in summary.schemas[c.schema_id].name
            ]
            for _s, _c, _m, _msg in mreader.iter_decoded_messages(topics=topics):
                decoded += 1
    except Exception:  # noqa: BLE001
        mcap_ok = False
    return {
        "doctor_rc": doctor.returncode,
        "doctor_tail": doctor.stdout.strip().splitlines()[-1:] if doctor.stdout else [],
        "rosbags_ok": rosbags_ok,
        "mcap_ros2_ok": mcap_ok,
        "mcap_ros2_decoded": decoded,
        "counts": counts,
        "doctor_ok": doctor.returncode == 0 and rosbags_ok and mcap_ok,
    }


def _body(args: Any) -> dict[str, Any]:
    out: Path = args.out
    bag = out / "bag"
    env = ros_env(claim_domain(220, 232))  # the same domain locks as the graph tests and scripts
    stats_file, counts_file = out / "recorder_stats.json", out / "published.json"
    rec_log, load_log = out / "recorder.log", out / "load_publisher.log"
    for p in (stats_file, counts_file):
        p.unlink(missing_ok=True)
    rec_cmd = [
        sys.executable, "-m", "picker_bag.recorder_node", "-o", str(bag), "--all", "--overwrite",
        "--ros-args", "-p", f"stats_file:={stats_file}",
    ]  # fmt: skip
    with open(rec_log, "wb") as rl:
        rec = subprocess.Popen(rec_cmd, env=env, stdout=rl, stderr=subprocess.STDOUT, start_new_session=True)
    load: subprocess.Popen[bytes] | None = None
    try:
        _wait_file_line(rec_log, "recording to", 30.0, rec)
        load_cmd = [
            sys.executable, "-m", "picker_eval.bench.load_publisher", "--duration", str(args.duration),
            "--seed", str(args.seed), "--counts", str(counts_file),
        ]  # fmt: skip
        with open(load_log, "wb") as ll:
            load = subprocess.Popen(
                load_cmd, env=env, stdout=ll, stderr=subprocess.STDOUT, start_new_session=True
            )
        # CPU over the load window only: from "publishing" (all matched) to the publisher's exit.
        deadline = time.monotonic() + 60.0
        while "publishing" not in (load_log.read_text(errors="replace") if load_log.exists() else ""):
            if load.poll() is not None:
                raise BenchError(
                    f"load publisher failed: {load_log.read_text(errors='replace').strip()[-300:]}"
                )
            if rec.poll() is not None:
                raise BenchError(f"recorder died: {rec_log.read_text(errors='replace').strip()[-300:]}")
            if time.monotonic() > deadline:
                raise BenchError("load publisher found no recorder subscription within 60 s")
            time.sleep(0.02)
        cpu_start = _cpu_s(rec.pid), time.monotonic()
        load.wait(timeout=args.duration + 60)
        cpu_end = _cpu_s(rec.pid), time.monotonic()
    finally:
        if load is not None and load.poll() is None:
            os.killpg(load.pid, signal.SIGINT)
            load.wait(timeout=10)
        if rec.poll() is None:
            os.killpg(rec.pid, signal.SIGINT)
        try:
            rec.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(rec.pid, signal.SIGKILL)
            raise BenchError("recorder did not close the bag within 60 s of SIGINT") from None
    if rec.returncode != 0:
        raise BenchError(
            f"recorder exited with {rec.returncode}: {rec_log.read_text(errors='replace')[-300:]}"
        )
    if not counts_file.exists():
        raise BenchError(f"load publisher failed: {load_log.read_text(errors='replace').strip()[-300:]}")
    published: dict[str, int] = json.loads(counts_file.read_text())
    stats = json.loads(stats_file.read_text())
    check = check_bag(bag)
    recorded: dict[str, int] = {k: int(v) for k, v in stats["recorded"].items()}
    read_back = check["counts"] if check["rosbags_ok"] else {}
    per_topic = {
        t: {"published": n, "recorded": recorded.get(t, 0), "read_back": read_back.get(t, 0)}
        for t, n in sorted(published.items())
    }
    lost = sum(max(0, v["published"] - v["read_back"]) for v in per_topic.values())
    window = max(1e-6, cpu_end[1] - cpu_start[1])
    raw_bytes = int(stats.get("received_bytes", 0))
    bag_bytes = int(stats["bytes_on_disk"])
    return {
        "lost_messages": lost,
        "topics": len(published),
        "messages": sum(v["read_back"] for v in per_topic.values()),
        "recorder_cpu_pct": round(100.0 * (cpu_end[0] - cpu_start[0]) / window, 1),
        "doctor_ok": bool(check["doctor_ok"]),
        "duration_s": args.duration,
        "bag_mib": round(bag_bytes / 1048576, 2),
        "compression_ratio": round(raw_bytes / bag_bytes, 2) if raw_bytes and bag_bytes else None,
        "max_backlog_mib": round(stats["max_backlog_bytes"] / 1048576, 2),
        "per_topic": per_topic,
        "check": {k: v for k, v in check.items() if k != "counts"},
        "bag": str(bag),
    }


def main(argv: list[str] | None = None) -> int:
    p = parser("record", __doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=10.0, help="seconds of load (default 10)")
    return run("record", _body, p, argv)


if __name__ == "__main__":
    sys.exit(main())
