#!/usr/bin/env bash
# Idempotent set-up: .venv from requirements.lock, the wheels' CMake path fix, colcon build of ros2_ws.
# Usage: scripts/setup.sh [--relock] [--clean]
#   PICKER_PYTHON=/path/to/python3 picks the interpreter (default: python3).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
die() { echo "setup.sh: $*" >&2; exit 1; }
trap 'echo "setup.sh: failed at line $LINENO (command: $BASH_COMMAND)" >&2' ERR
log() { [ -n "${PICKER_QUIET:-}" ] || echo "setup.sh: $*"; }

RELOCK=0; CLEAN=0
for a in "$@"; do
  case "$a" in
    --relock) RELOCK=1 ;;
    --clean) CLEAN=1 ;;
    -h|--help) sed -n '2,4p' "$0"; exit 0 ;;
    *) die "unknown option '$a' (try --help)" ;;
  esac
done

[ "$(uname -s)" = Linux ] || die "needs Linux (the ROS 2 Jazzy wheels are manylinux x86_64 only), found $(uname -s)"
[ "$(uname -m)" = x86_64 ] || die "needs x86_64 (the ROS 2 Jazzy wheels are manylinux x86_64 only), found $(uname -m)"
PY="${PICKER_PYTHON:-python3}"
command -v "$PY" >/dev/null 2>&1 || die "no '$PY' on PATH; install Python 3.10-3.14 or set PICKER_PYTHON"
ver=$("$PY" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
"$PY" -c 'import sys; sys.exit(0 if (3, 10) <= sys.version_info[:2] <= (3, 14) else 1)' \
  || die "needs Python 3.10-3.14 (the ROS 2 Jazzy wheels' range), found $ver at $(command -v "$PY")"
command -v cmake >/dev/null 2>&1 || die "needs cmake (e.g. apt-get install cmake) to build the interface packages"
command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || die "needs a C compiler (e.g. apt-get install build-essential)"

# A process started from another venv inherits the wheels' bootstrap variables: start clean.
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE PYTHONPATH AMENT_PREFIX_PATH CMAKE_PREFIX_PATH COLCON_PREFIX_PATH || true
VENV="$ROOT/.venv"
[ "$CLEAN" = 1 ] && rm -rf "$VENV" ros2_ws/build ros2_ws/install ros2_ws/log
if [ ! -x "$VENV/bin/python" ]; then
  log "creating $VENV with $PY ($ver)"
  "$PY" -m venv "$VENV" || die "python -m venv failed (Debian/Ubuntu: apt-get install python3-venv)"
fi
VPY="$VENV/bin/python"
stamp_of() { cat "$@" 2>/dev/null | sha256sum | cut -c1-16; }

if [ "$RELOCK" = 1 ]; then
  log "resolving requirements.in afresh"
  "$VPY" -m pip install -q --upgrade -r requirements.in || die "pip install -r requirements.in failed"
  { echo "# Full pinned set, generated from requirements.in by scripts/setup.sh --relock."
    # The ROS wheels also install egg-info records of their Python packages (rclpy, std_msgs, ...): those
    # are not PyPI distributions, so they stay out of the lock.
    "$VPY" - <<'PY'
import importlib.metadata as md
for d in sorted(md.distributions(), key=lambda d: d.metadata["Name"].lower()):
    if not str(getattr(d, "_path", "")).endswith(".egg-info"):
        print(f'{d.metadata["Name"]}=={d.version}')
PY
  } > requirements.lock
fi
want=$(stamp_of requirements.lock)
if [ "$(cat "$VENV/.picker_lock" 2>/dev/null)" != "$want" ]; then
  log "installing requirements.lock into .venv (first run: ~2 min)"
  "$VPY" -m pip install -q --disable-pip-version-check -r requirements.lock \
    || die "pip install -r requirements.lock failed (see the pip output above)"
  rm -f "$VENV/.picker_cmake_fixed"
  echo "$want" > "$VENV/.picker_lock"
fi

# The wheels' CMake export files name the wheel build machine's Python (/opt/python/cpXY-cpXY/...).
if [ ! -f "$VENV/.picker_cmake_fixed" ]; then
  inc=$("$VPY" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
  npinc=$("$VPY" -c 'import numpy; print(numpy.get_include())')
  { grep -rlE '/opt/python/cp3[0-9]+-cp3[0-9]+' "$VENV/share" --include='*.cmake' 2>/dev/null || true; } | while read -r f; do
    sed -i -E "s#/opt/python/cp3[0-9]+-cp3[0-9]+/lib/python3\.[0-9]+/site-packages/numpy/_core/include#${npinc}#g; s#/opt/python/cp3[0-9]+-cp3[0-9]+/include/python3\.[0-9]+#${inc}#g" "$f"
  done
  touch "$VENV/.picker_cmake_fixed"
fi

export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV" VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH"
bases=(ros2_ws/src)
# compat/ holds what a pip-only install lacks and a stock Jazzy install has; each piece is built only where
# the genuine one is missing (and kept once built: it is then the one this workspace uses).
# tf2_msgs (not on PyPI): the TFMessage interface.
if ! env -u PYTHONPATH "$VPY" -c 'import tf2_msgs.msg' >/dev/null 2>&1 || [ -d ros2_ws/install/tf2_msgs ]; then
  bases+=(compat/tf2_msgs)
fi
# picker_compat (ros2cli is not on PyPI): the fallback ros2 CLI behind scripts/bin/ros2. A `ros2` on PATH
# that is some checkout's scripts/bin/ros2 (it names picker_compat) is a fallback, not the genuine CLI.
found_ros2=$(command -v ros2 2>/dev/null || true)
if [ -z "$found_ros2" ] || grep -q 'picker_compat' "$found_ros2" 2>/dev/null || [ -d ros2_ws/install/picker_compat ]; then
  bases+=(compat/picker_compat)
fi
src_stamp=$( { find -L "${bases[@]}" \( -name package.xml -o -name CMakeLists.txt -o -name setup.py \
    -o -name setup.cfg -o -name '*.msg' -o -name '*.action' -o -name '*.srv' \) -not -path '*/build/*' \
    -print0 | sort -z | xargs -0 sha256sum; echo "$ver ${bases[*]}"
  # picker_bringup installs config/ by name (its setup.py globs): a file added or removed needs a build.
  find config -type f | sort; } | sha256sum | cut -c1-16)
if [ "$(cat ros2_ws/install/.picker_build 2>/dev/null)" != "$src_stamp" ]; then
  log "building ros2_ws with colcon (first run: ~1 min)"
  (cd ros2_ws && "$VENV/bin/colcon" --log-base log build --symlink-install \
      --base-paths "${bases[@]/#/$ROOT/}" \
      --cmake-args -DPython3_EXECUTABLE="$VPY" -DPYTHON_EXECUTABLE="$VPY" -DBUILD_TESTING=OFF \
      --event-handlers console_cohesion- summary+ > "$ROOT/ros2_ws/colcon_build.log" 2>&1) \
    || { tail -n 30 ros2_ws/colcon_build.log >&2; die "colcon build failed (full log: ros2_ws/colcon_build.log)"; }
  # colcon never removes a package that left the sources (renamed, moved): drop its install and build
  # trees, or the ament index would still offer its stale executables.
  built=$("$VENV/bin/colcon" list --names-only --base-paths "${bases[@]/#/$ROOT/}" 2>/dev/null) \
    || die "colcon list failed"
  for d in ros2_ws/install/*/share/colcon-core/packages/*; do
    [ -e "$d" ] || continue
    pkg=${d##*/}
    if ! grep -qx "$pkg" <<< "$built"; then
      log "removing $pkg from ros2_ws/install (no longer in the sources)"
      rm -rf "ros2_ws/install/$pkg" "ros2_ws/build/$pkg"
    fi
  done
  echo "$src_stamp" > ros2_ws/install/.picker_build
fi
log "ready: source scripts/env.sh"
