#!/usr/bin/env bash
# Cut the committed sample bag bags/samples/harvest_timing (used by tests/unit/test_bound_vs_bags.py) out of a
# recorded harvest: the topics the timing analysis reads (joint_states, arm/servo_state, odom, sim/events,
# sim/fruits, planner/status, gripper/state, /clock), every message as recorded (raw CDR), no images.
# Usage: scripts/make_harvest_sample_bag.sh HARVEST_BAG [OUT]   (default OUT bags/samples/harvest_timing)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SRC="${1:?usage: scripts/make_harvest_sample_bag.sh HARVEST_BAG [OUT]}"
OUT="${2:-$ROOT/bags/samples/harvest_timing}"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
rm -rf "$OUT"
python - "$SRC" "$OUT" <<'PY'
import sys
from pathlib import Path

from picker_bag.qos import from_rosbags
from picker_bag.types import TypeRegistry
from picker_bag.writer import BagWriter, TopicSpec, WriterOptions
from rosbags.highlevel import AnyReader

TOPICS = {"/joint_states", "/arm/servo_state", "/odom", "/sim/events", "/sim/fruits", "/planner/status",
          "/gripper/state", "/clock"}
src, out = Path(sys.argv[1]), Path(sys.argv[2])
with AnyReader([src]) as reader:
    conns = [c for c in reader.connections if c.topic in TOPICS]
    missing = TOPICS - {c.topic for c in conns}
    if missing:
        sys.exit(f"make_harvest_sample_bag: {src} lacks {sorted(missing)}")
    writer = BagWriter(out, TypeRegistry(), WriterOptions(zstd_level=19, chunk_bytes=4 << 20, chunk_max_age_s=1e9,
                                                          reserve_bytes=0))
    writer.open()
    for c in conns:
        writer.add_topic(TopicSpec(c.topic, c.msgtype, tuple(from_rosbags(q) for q in c.ext.offered_qos_profiles),
                                   type_hash=c.digest, msgdef=c.msgdef.data))
    for conn, t_ns, raw in reader.messages(connections=conns):
        writer.write(conn.topic, t_ns, raw)
    writer.close()
PY
du -sh "$OUT"
