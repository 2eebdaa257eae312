# Environment of this workspace. Source it, do not run it:
#     . /path/to/repo/env.sh          (bash or zsh, from any directory)
#     SWARM_ROOT=/path/to/repo . /path/to/repo/env.sh     (plain sh / dash)
# It activates .venv (Python, rclpy and the ROS 2 Jazzy wheels, colcon), then overlays the
# colcon workspace in install/ (swarm_msgs and the ament_python packages), the way
# `source /opt/ros/jazzy/setup.bash && source install/local_setup.bash` would on a full
# ROS 2 install, and puts every package's executables (install/<pkg>/lib/<pkg>) on PATH.
# Sourcing it again is harmless (no duplicate path entries). Built by `make setup`.

_swarm_env_file=
if [ -n "${BASH_VERSION:-}" ]; then
  eval '_swarm_env_file=${BASH_SOURCE[0]}'
elif [ -n "${ZSH_VERSION:-}" ]; then
  eval '_swarm_env_file=${(%):-%x}'
fi
if [ -n "$_swarm_env_file" ]; then
  SWARM_ROOT=$(cd "$(dirname "$_swarm_env_file")" >/dev/null && pwd)
else
  SWARM_ROOT=${SWARM_ROOT:-$PWD}
fi
unset _swarm_env_file

if [ ! -f "$SWARM_ROOT/env.sh" ] || [ ! -f "$SWARM_ROOT/Makefile" ]; then
  echo "env.sh: cannot locate the repository (got '$SWARM_ROOT'); set SWARM_ROOT" >&2
  unset SWARM_ROOT
  return 1 2>/dev/null || exit 1
fi
export SWARM_ROOT

# Tolerate `set -u` in the calling shell while sourcing colcon's scripts.
_swarm_nounset=
case $- in *u*) _swarm_nounset=1; set +u ;; esac

# _swarm_prepend VAR DIR: put DIR in front of the colon list VAR unless it is there already.
_swarm_prepend() {
  eval "_swarm_value=\${$1:-}"
  case ":$_swarm_value:" in
    *":$2:"*) ;;
    ::) eval "export $1=\"\$2\"" ;;
    *) eval "export $1=\"\$2:\$_swarm_value\"" ;;
  esac
  unset _swarm_value
}

# --- the venv: interpreter, PyPI packages, and a ROS install prefix (share/, lib/)
_swarm_venv=$SWARM_ROOT/.venv
export VIRTUAL_ENV="$_swarm_venv"
_swarm_prepend PATH "$_swarm_venv/bin"
_swarm_prepend AMENT_PREFIX_PATH "$_swarm_venv"
_swarm_prepend CMAKE_PREFIX_PATH "$_swarm_venv"
# The libraries of the ROS wheels. ros-wheels-bootstrapper would otherwise re-exec every
# Python process once to set exactly these; setting them here saves that restart.
for _swarm_d in $(command ls "$_swarm_venv/lib" 2>/dev/null); do
  case $_swarm_d in
    python3*)
      for _swarm_l in $(command ls "$_swarm_venv/lib/$_swarm_d/site-packages" 2>/dev/null); do
        case $_swarm_l in
          ros_*.libs) _swarm_prepend LD_LIBRARY_PATH "$_swarm_venv/lib/$_swarm_d/site-packages/$_swarm_l" ;;
        esac
      done
      ;;
  esac
done
_swarm_prepend LD_LIBRARY_PATH "$_swarm_venv/lib"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1

export ROS_VERSION=2
export ROS_PYTHON_VERSION=3
export ROS_DISTRO=jazzy
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Keep DDS discovery on this host; tests give each process its own ROS_DOMAIN_ID.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# Fast DDS transports: shared memory with segments large enough for a batch of views.
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$SWARM_ROOT/fastdds.xml}"

# --- the colcon workspace overlay (after `make setup`)
_swarm_install=$SWARM_ROOT/install
if [ -f "$_swarm_install/local_setup.sh" ]; then
  export COLCON_CURRENT_PREFIX="$_swarm_install"
  if [ -n "${BASH_VERSION:-}" ]; then
    . "$_swarm_install/local_setup.bash"
  elif [ -n "${ZSH_VERSION:-}" ]; then
    . "$_swarm_install/local_setup.zsh"
  else
    . "$_swarm_install/local_setup.sh"
  fi
  unset COLCON_CURRENT_PREFIX
  # Executables: what `ros2 run <pkg> <exe>` finds in install/<pkg>/lib/<pkg>.
  for _swarm_d in $(command ls "$_swarm_install" 2>/dev/null); do
    if [ -d "$_swarm_install/$_swarm_d/lib/$_swarm_d" ]; then
      _swarm_prepend PATH "$_swarm_install/$_swarm_d/lib/$_swarm_d"
    fi
  done
fi

unset _swarm_venv _swarm_install _swarm_d _swarm_l
unset -f _swarm_prepend
if [ -n "$_swarm_nounset" ]; then set -u; fi
unset _swarm_nounset
