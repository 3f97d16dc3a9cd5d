# Source this file (bash or zsh) to use the project's Python / ROS 2 environment built by
# scripts/setup-python.sh:   source scripts/ros-env.sh
#
# Sets, relative to the repo root found from this file's own location:
#   PATH                 .venv/bin first (python, pytest, colcon, cmake)
#   PYTHONPATH           the built suspension_msgs site-packages
#   LD_LIBRARY_PATH      suspension_msgs' install lib, .venv/lib and the wheels' ros_*.libs
#   _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
#                        the ros-wheels-bootstrapper .pth otherwise re-execs every venv
#                        Python to set LD_LIBRARY_PATH itself (in a random order); it is
#                        already complete here
#   AMENT_PREFIX_PATH, CMAKE_PREFIX_PATH
#                        build/ros/install/suspension_msgs, then .venv
#   RMW_IMPLEMENTATION=rmw_fastrtps_cpp (the only RMW the venv has)
#   ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless already set to LOCALHOST, OFF or
#                        SYSTEM_DEFAULT. SUBNET is refused (reset to LOCALHOST with a
#                        warning) unless DBW_ALLOW_SUBNET=1: DDS traffic of this project
#                        stays on the loopback by default. (ROS 2 itself defaults to SUBNET.)
# ROS_DOMAIN_ID is left to the caller: give every test run its own.
# Sourcing it again does not grow the path variables. It sets no shell options.

if [ -n "${BASH_VERSION:-}" ]; then
  _dbw_self="${BASH_SOURCE[0]}"
elif [ -n "${ZSH_VERSION:-}" ]; then
  _dbw_self="${(%):-%x}"
else
  _dbw_self="$0"
fi
_dbw_root="$(cd "$(dirname "$_dbw_self")/.." && pwd)"

# _dbw_prepend VAR DIR: put DIR first in the colon list VAR, dropping other copies of it.
_dbw_prepend() {
  eval "_dbw_cur=\${$1:-}"
  _dbw_new="$2"
  _dbw_rest=":${_dbw_cur}:"
  while case "$_dbw_rest" in *":$2:"*) true ;; *) false ;; esac; do
    _dbw_rest="${_dbw_rest%%:"$2":*}:${_dbw_rest#*:"$2":}"
  done
  _dbw_rest="${_dbw_rest#:}"
  _dbw_rest="${_dbw_rest%:}"
  [ -n "$_dbw_rest" ] && _dbw_new="$_dbw_new:$_dbw_rest"
  export "$1=$_dbw_new"
  unset _dbw_cur _dbw_new _dbw_rest
}

_dbw_venv="$_dbw_root/.venv"
_dbw_inst="$_dbw_root/build/ros/install/suspension_msgs"
_dbw_site="$_dbw_venv/lib/python3.11/site-packages"

if [ ! -x "$_dbw_venv/bin/python" ]; then
  echo "ros-env.sh: $_dbw_venv is missing: run scripts/setup-python.sh first" >&2
  unset _dbw_self _dbw_root _dbw_venv _dbw_inst _dbw_site
  unset -f _dbw_prepend
  return 1 2>/dev/null || exit 1
fi
if [ ! -d "$_dbw_inst/lib/python3.11/site-packages/suspension_msgs" ]; then
  echo "ros-env.sh: warning: suspension_msgs is not built: run scripts/setup-python.sh" >&2
fi

_dbw_prepend PATH "$_dbw_venv/bin"

_dbw_prepend PYTHONPATH "$_dbw_inst/lib/python3.11/site-packages"

# Same set as ros_wheels_bootstrapper computes: <venv>/lib and site-packages/ros_*.libs.
for _dbw_d in "$_dbw_site"/ros_*.libs; do
  [ -d "$_dbw_d" ] && _dbw_prepend LD_LIBRARY_PATH "$_dbw_d"
done
_dbw_prepend LD_LIBRARY_PATH "$_dbw_venv/lib"
_dbw_prepend LD_LIBRARY_PATH "$_dbw_inst/lib"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1

_dbw_prepend AMENT_PREFIX_PATH "$_dbw_venv"
_dbw_prepend AMENT_PREFIX_PATH "$_dbw_inst"
_dbw_prepend CMAKE_PREFIX_PATH "$_dbw_venv"
_dbw_prepend CMAKE_PREFIX_PATH "$_dbw_inst"

export RMW_IMPLEMENTATION=rmw_fastrtps_cpp

case "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" in
  LOCALHOST | OFF | SYSTEM_DEFAULT) ;;
  SUBNET)
    if [ "${DBW_ALLOW_SUBNET:-0}" != 1 ]; then
      echo "ros-env.sh: ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET refused, using LOCALHOST (set DBW_ALLOW_SUBNET=1 to allow SUBNET)" >&2
      export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    fi
    ;;
  "") export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ;;
  *)
    echo "ros-env.sh: unknown ROS_AUTOMATIC_DISCOVERY_RANGE='$ROS_AUTOMATIC_DISCOVERY_RANGE', using LOCALHOST" >&2
    export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    ;;
esac

unset _dbw_self _dbw_root _dbw_venv _dbw_inst _dbw_site _dbw_d
unset -f _dbw_prepend
