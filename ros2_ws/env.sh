# Source this file (bash) for a DDArm shell: the venv's ROS 2 Jazzy, the workspace's
# install/, and localhost-only discovery. `make shell` opens such a shell.
#   source ros2_ws/env.sh
case $- in *u*) _ddarm_nounset=1; set +u;; *) _ddarm_nounset=;; esac  # colcon's scripts need it off
_ddarm_ws="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
_ddarm_root="$(dirname "$_ddarm_ws")"
export DDARM_ROOT="$_ddarm_root"
# shellcheck disable=SC1091
source "$_ddarm_root/.venv/bin/activate"
# The wheels make the venv a ROS prefix but do not set these (TOOLCHAIN.md).
case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *)
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}";; esac
case ":${CMAKE_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *)
  export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}";; esac
if [ -f "$_ddarm_ws/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_ddarm_ws/install/setup.bash"
fi
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Who may talk to the graph: this machine only, unless you open it on purpose.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
# Fast DDS: free a sample's memory once it is taken (ros2_ws/fastdds_profiles.xml); the
# ROS QoS of each topic still applies. A profiles file of your own takes precedence.
if [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ]; then
  export FASTRTPS_DEFAULT_PROFILES_FILE="$_ddarm_ws/fastdds_profiles.xml" RMW_FASTRTPS_USE_QOS_FROM_XML=1
fi
[ -n "$_ddarm_nounset" ] && set -u
unset _ddarm_ws _ddarm_root _ddarm_nounset
