# source ./env.sh : a shell in which every heli-ftc command runs (after `make setup`).
# Works in bash and zsh. Sets localhost-only discovery unless you chose otherwise (every
# heli-ftc process then runs Fast DDS on UDP over 127.0.0.1: heli_common/heli_common/system/ddsconfig.py).
if [ -n "${BASH_SOURCE:-}" ]; then _heli_root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
else _heli_root="$(cd "$(dirname "$0")" && pwd)"; fi
if [ ! -f "$_heli_root/install/setup.bash" ] || [ ! -x "$_heli_root/.venv/bin/python" ]; then
  echo "heli-ftc: not built yet; run 'make setup' in $_heli_root" >&2
else
  if [ "$(cat "$_heli_root/.heli-mode" 2>/dev/null)" = system ]; then
    . /opt/ros/jazzy/setup.sh
  fi
  VIRTUAL_ENV_DISABLE_PROMPT=1 . "$_heli_root/.venv/bin/activate"
  if [ "$(cat "$_heli_root/.heli-mode" 2>/dev/null)" = wheels ]; then
    case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *)
      export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}";; esac
  fi
  COLCON_CURRENT_PREFIX="$_heli_root/install" . "$_heli_root/install/local_setup.sh"
  # colcon installs console scripts to lib/<pkg>/ (where `ros2 run` looks), not bin/: add them to PATH
  for _heli_d in "$_heli_root"/install/*/lib/heli_*; do
    case ":$PATH:" in *":$_heli_d:"*) ;; *) PATH="$_heli_d:$PATH";; esac
  done
  export PATH
  export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
  export HELI_FTC_ROOT="$_heli_root"
  unset _heli_d
fi
unset _heli_root
