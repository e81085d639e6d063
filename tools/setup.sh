#!/usr/bin/env bash
# make setup: everything a fresh Debian 12 machine with Python 3.11 needs to build and run heli-ftc.
#  - Debian's cmake and g++ if missing (apt-get, as root or with sudo), and chromium (browser tests);
#  - with /opt/ros/jazzy: that ROS, plus a venv (--system-site-packages) for the Python extras;
#    without it: a venv .venv with the pinned ros-jazzy-* wheels of requirements.txt;
#  - colcon build of the workspace into build/ install/.
# Idempotent: each step is skipped while the hash of its inputs is unchanged.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VENV="$ROOT/.venv"
PY="${PYTHON:-python3.11}"
command -v "$PY" >/dev/null 2>&1 || PY=python3
say() { printf '[setup] %s\n' "$*"; }
t0=$(date +%s)

hash_of() { cat "$@" 2>/dev/null | sha256sum | cut -c1-16; }

# 1. Debian build tools
missing=()
command -v cmake >/dev/null 2>&1 || missing+=(cmake)
command -v g++ >/dev/null 2>&1 || missing+=(g++)
command -v make >/dev/null 2>&1 || missing+=(make)
# Debian's Chromium for heli_dashboard's browser tests (Playwright drives /usr/bin/chromium; its
# own browser download does not work here), without its desktop recommendations; skipped when
# present
browser=()
[ -x /usr/bin/chromium ] || browser=(chromium fonts-liberation)
if [ ${#missing[@]} -gt 0 ] || [ ${#browser[@]} -gt 0 ]; then
  say "installing Debian packages: ${missing[*]} ${browser[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  if [ ${#missing[@]} -gt 0 ]; then
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
  fi
  if [ ${#browser[@]} -gt 0 ]; then
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
      "${browser[@]}" >/dev/null
  fi
fi

# 2. ROS: /opt/ros/jazzy if present, the pinned PyPI wheels otherwise
if [ -f /opt/ros/jazzy/setup.bash ] && [ -z "${HELI_FORCE_WHEELS:-}" ]; then
  MODE=system
  REQ="$ROOT/requirements-extras.txt"
else
  MODE=wheels
  REQ="$ROOT/requirements.txt"
fi
want="$MODE-$(hash_of "$REQ")-$("$PY" -c 'import sys; print(sys.version.split()[0])')"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$VENV/.heli-stamp" 2>/dev/null)" != "$want" ]; then
  say "creating venv ($MODE) in .venv"
  rm -rf "$VENV"
  if [ "$MODE" = system ]; then
    "$PY" -m venv --system-site-packages "$VENV"
  else
    "$PY" -m venv "$VENV"
  fi
  say "pip install -r $(basename "$REQ") (about a minute)"
  # (this machine's pip config adds local mirrors; their "Location ... is ignored" notes are noise)
  "$VENV/bin/python" -m pip install -q -r "$REQ" 2> >(grep -v 'is ignored: it is neither' >&2)
  echo "$want" > "$VENV/.heli-stamp"
else
  say "venv up to date"
fi
echo "$MODE" > "$ROOT/.heli-mode"

# 3. colcon build, skipped while no package file (nor the console-script writer) changed
src_hash=$( (find heli_* -type f ! -name '*.pyc' ! -path '*/__pycache__/*' ! -path '*/test/*' -print0;
  printf '%s\0' tools/console_scripts.py) | sort -z | xargs -0 sha256sum | sha256sum | cut -c1-16)
src_hash="$src_hash-$(cat "$VENV/.heli-stamp")"
if [ -f install/setup.bash ] && [ "$(cat build/.heli-stamp 2>/dev/null)" = "$src_hash" ]; then
  say "workspace up to date"
else
  say "colcon build"
  set +u
  if [ "$MODE" = system ]; then source /opt/ros/jazzy/setup.bash; fi
  source "$VENV/bin/activate"
  set -u
  cmake_args=(-DBUILD_TESTING=OFF)
  if [ "$MODE" = wheels ]; then
    export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
    cmake_args+=(-DCMAKE_PROJECT_INCLUDE="$ROOT/tools/wheel_include_fix.cmake")
  fi
  # one build at a time in this tree (concurrent make setup / helpers)
  exec 9>"$ROOT/.colcon.lock"; flock 9
  mkdir -p log
  colcon --log-base log build --base-paths heli_* --event-handlers console_cohesion- summary- \
    --cmake-args "${cmake_args[@]}" > log/colcon-build.txt 2>&1 || {
      mkdir -p log; tail -n 60 log/colcon-build.txt >&2; say "colcon build FAILED (log/colcon-build.txt)"; exit 1; }
  mkdir -p build && echo "$src_hash" > build/.heli-stamp
fi
say "ready in $(( $(date +%s) - t0 )) s; now: source ./env.sh"
