#!/usr/bin/env bash
# Stop the processes a run started (and only those): SIGINT, then SIGTERM, then SIGKILL.
# Usage: scripts/stop_all.sh [--run RUN]   (default $PICKER_RUN or "manual")
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RUN="${PICKER_RUN:-manual}"
[ "${1:-}" = --run ] && RUN="${2:?--run needs a name}"
LOGDIR="$ROOT/log/$RUN"
[ -d "$LOGDIR" ] || { echo "stop_all.sh: no run '$RUN' under log/"; exit 0; }
# shellcheck source=lib/procs.sh
source "$ROOT/scripts/lib/procs.sh"
# The supervisor first, alone: it stops its children itself (SIGINT, SIGTERM, SIGKILL 5 s apart), and a
# child stopped before it would be respawned. Its specs go with it, so nothing restarts the run.
if [ -f "$LOGDIR/supervisor.pid" ]; then
  sup=$(cat "$LOGDIR/supervisor.pid")
  if alive_pid "$sup"; then
    kill -INT -- "-$sup" 2>/dev/null
    for _ in $(seq 1 250); do alive_pid "$sup" || break; sleep 0.1; done
    alive_pid "$sup" && kill -KILL -- "-$sup" 2>/dev/null
  fi
  rm -f "$LOGDIR/supervisor.pid"
fi
rm -rf "$LOGDIR/supervise"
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
