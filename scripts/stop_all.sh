#!/usr/bin/env bash
# Stop the processes a run started (and only those): SIGINT, then SIGTERM, then SIGKILL.
# Usage: scripts/stop_all.sh [--run RUN]   (default $PICKER_RUN or "manual")
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RUN="${PICKER_RUN:-manual}"
[ "${1:-}" = --run ] && RUN="${2:?--run needs a name}"
LOGDIR="$ROOT/log/$RUN"
[ -d "$LOGDIR" ] || { echo "stop_all.sh: no run '$RUN' under log/"; exit 0; }
# Running, not a zombie: a node that exited stays one until its parent reaps it (in a container whose
# init never reaps, for ever), and signal 0 still reaches it.
alive_pid() {
  kill -0 "$1" 2>/dev/null || return 1
  [ -r "/proc/$1/stat" ] || return 0
  local st; st=$(sed 's/.*) //' "/proc/$1/stat" | cut -d' ' -f1)
  [ "$st" != Z ] && [ "$st" != X ]
}
pids=()
for f in "$LOGDIR"/*.pid; do
  [ -f "$f" ] || continue
  pid=$(cat "$f"); alive_pid "$pid" && pids+=("$pid") && kill -INT -- "-$pid" 2>/dev/null
done
for sig in INT TERM KILL; do
  [ ${#pids[@]} -eq 0 ] && break
  for _ in $(seq 1 50); do
    alive=(); for p in "${pids[@]}"; do alive_pid "$p" && alive+=("$p"); done
    pids=("${alive[@]+"${alive[@]}"}"); [ ${#pids[@]} -eq 0 ] && break; sleep 0.1
  done
  [ "$sig" = KILL ] && break
  next=TERM; [ "$sig" = TERM ] && next=KILL
  for p in "${pids[@]+"${pids[@]}"}"; do kill "-$next" -- "-$p" 2>/dev/null; done
done
rm -f "$LOGDIR"/*.pid
echo "stop_all.sh: run '$RUN' stopped"
