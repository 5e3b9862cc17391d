# A private ROS_DOMAIN_ID for the lifetime of the calling shell (sourced, not run).
# claim_domain LO HI: takes an exclusive flock on the first free <lock dir>/picker_ros_domain_<d>.lock for
#   d in [LO, HI) (tried from a per-process offset) on a file descriptor this shell keeps open, and sets
#   ROS_DOMAIN_ID=d (exported) and PICKER_DOMAIN_FD; returns 1 when every id is taken. Lock dir: /tmp, or
#   $PICKER_DOMAIN_LOCK_DIR. The same lock files as picker_eval.domain (benchmarks, the graph tests), so
#   scripts, benchmarks and tests never share a domain.
# The lock is released when the descriptor closes: when this shell and every child that inherited it
# (the nodes it started) have exited, never earlier. Call it in the script's own shell, not in $(...):
# a subshell's descriptor, and with it the lock, dies with the subshell.
claim_domain() {
  local lo=$1 hi=$2 n i d fd dir="${PICKER_DOMAIN_LOCK_DIR:-/tmp}"
  command -v flock > /dev/null || { echo "claim_domain: needs flock (util-linux)" >&2; return 1; }
  n=$((hi - lo))
  [ "$n" -gt 0 ] || { echo "claim_domain: empty range [$lo, $hi)" >&2; return 1; }
  for ((i = 0; i < n; i++)); do
    d=$((lo + ($$ + i) % n))
    exec {fd}> "$dir/picker_ros_domain_$d.lock" || continue
    if flock -n "$fd"; then
      export ROS_DOMAIN_ID=$d
      PICKER_DOMAIN_FD=$fd
      return 0
    fi
    exec {fd}>&-
  done
  echo "claim_domain: no free ROS_DOMAIN_ID in [$lo, $hi)" >&2
  return 1
}
