# Source me (bash): puts the project's venv, the minimal `ros2` front end and the colcon
# workspace on this shell.   source env.sh
# colcon's and venv's scripts read unset variables: relax `set -u` while sourcing.
case $- in *u*) _tail_ilc_nounset=1; set +u ;; *) _tail_ilc_nounset= ;; esac
_tail_ilc_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
if [[ ! -f "$_tail_ilc_root/install/setup.bash" || ! -x "$_tail_ilc_root/.venv/bin/python" ]]; then
  echo "env.sh: workspace not set up yet; run 'make setup' in $_tail_ilc_root" >&2
  unset _tail_ilc_root
  [[ -n "$_tail_ilc_nounset" ]] && set -u
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$_tail_ilc_root/.venv/bin/activate"
# Pitfall 3: install/setup.bash does not put the venv on AMENT_PREFIX_PATH, but the
# wheel packages are registered in the venv's ament index.
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
# shellcheck disable=SC1091
source "$_tail_ilc_root/install/setup.bash"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Large shared-memory segments for the project's large messages (see the file); with
# localhost discovery (set ROS_AUTOMATIC_DISCOVERY_RANGE before sourcing) the loopback
# variant, whose UDP sockets listen on 127.0.0.1 only.
if [[ "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" == LOCALHOST ]]; then
  _tail_ilc_profile=fastdds_localhost.xml
else
  _tail_ilc_profile=fastdds.xml
fi
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$_tail_ilc_root/src/tail_ilc_bringup/config/$_tail_ilc_profile}"
unset _tail_ilc_profile
# rmw_fastrtps then takes the history memory policy from that profile (see the file).
export RMW_FASTRTPS_USE_QOS_FROM_XML="${RMW_FASTRTPS_USE_QOS_FROM_XML:-1}"
export TAIL_ILC_ROOT="$_tail_ilc_root"
unset _tail_ilc_root
[[ -n "$_tail_ilc_nounset" ]] && set -u
unset _tail_ilc_nounset
