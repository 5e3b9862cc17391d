#!/usr/bin/env bash
# Regenerate bags/samples/stereo_small: a few seconds of the simulator's stereo pair with the detections of a
# live stereo_ripeness node (used by the graph test test_replay_redetect.py: replaying the images into a
# fresh stereo_ripeness must reproduce those detections). Runs sim_bridge + stereo_ripeness + recorder on a
# private DDS domain; the recorder stops validly at 4.5 MiB.
# Usage: scripts/make_stereo_sample_bag.sh [OUT] [PAIRS]   (default bags/samples/stereo_small, 5 detections)
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-$ROOT/bags/samples/stereo_small}"
PAIRS="${2:-5}"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
# shellcheck source=lib/domain.sh
source "$ROOT/scripts/lib/domain.sh"
claim_domain 20 100 || exit 1  # held until this script and its nodes have exited
TMP=$(mktemp -d)
BIN="$ROOT/ros2_ws/install"
pids=()
cleanup() { for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT
TOPICS=/stereo/left/image_raw,/stereo/right/image_raw,/stereo/left/camera_info,/stereo/right/camera_info
TOPICS=$TOPICS,/tf,/tf_static,/clock,/global/stereo/fruits
python -m picker_bag.recorder_node -o "$OUT" --overwrite --max-bag-size-mb 4.5 \
  --ros-args -p all_topics:=false -p "topics:=$TOPICS" > "$TMP/recorder.log" 2>&1 &
REC=$!
"$BIN/picker_perception/lib/picker_perception/stereo_ripeness" --ros-args \
  --params-file "$ROOT/config/stereo_ripeness.yaml" -p use_sim_time:=true > "$TMP/stereo.log" 2>&1 &
pids+=($!)
"$BIN/picker_sim/lib/picker_sim/sim_bridge" --ros-args --params-file "$ROOT/config/sim_bridge.yaml" \
  -p stereo_rate_hz:=1.0 -p fixed_camera_rate_hz:=0.0 -p hand_camera_rate_hz:=0.0 > "$TMP/sim.log" 2>&1 &
pids+=($!)
# Record until stereo_ripeness has published PAIRS detection arrays (at most 10 min).
python - "$PAIRS" <<'PY'
import sys, time
import rclpy
from picker_common import qos
from picker_interfaces.msg import FruitArray
rclpy.init()
node = rclpy.create_node("stereo_sample_watch")
got = []
node.create_subscription(FruitArray, "global/stereo/fruits", got.append, qos.STATE)
deadline = time.monotonic() + 600
while len(got) < int(sys.argv[1]) and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.2)
print(f"make_stereo_sample_bag: saw {len(got)} detection arrays, {sum(len(m.fruits) for m in got)} fruit")
PY
sleep 1
kill -INT $REC; wait $REC || true
cleanup; trap - EXIT
tail -n 1 "$TMP/recorder.log"
ros2 bag info "$OUT" || { tail -n 20 "$TMP"/*.log; exit 1; }
rm -rf "$TMP"
