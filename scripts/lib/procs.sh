# Process helpers shared by the scripts (sourced, not run).
# alive_pid PID: running, not a zombie. A node that exited stays a zombie until its parent reaps it (in a
#   container whose init never reaps, for ever), and signal 0 still reaches it.
alive_pid() {
  kill -0 "$1" 2>/dev/null || return 1
  [ -r "/proc/$1/stat" ] || return 0
  local st; st=$(sed 's/.*) //' "/proc/$1/stat" | cut -d' ' -f1)
  [ "$st" != Z ] && [ "$st" != X ]
}
# alive_pidfile FILE: the pid in FILE runs.
alive_pidfile() {
  [ -f "$1" ] && alive_pid "$(cat "$1" 2>/dev/null)"
}
