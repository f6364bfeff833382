# Environment of the project: source it before running anything by hand.
#
#   source ros_ws/env.sh
#
# It activates the venv, sources the colcon install (if built) and keeps DDS on loopback:
#   ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a Fast DDS profile whose only transport is
#   UDPv4 on 127.0.0.1. To run nodes on several machines, override both on purpose *before*
#   sourcing (see README, "Running on several machines"):
#   export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET; export FASTDDS_DEFAULT_PROFILES_FILE=/your/profile.xml
#   (ros_ws/fastdds_veth.xml.in, rendered with the machine's address on the link, is one)
# ROS_DOMAIN_ID: kept when already set, otherwise a random one (1..100) is chosen, so two runs
# do not cross-talk; export the same value in every terminal that must see the others.

_ag_ws="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
_ag_root="$(dirname "$_ag_ws")"
export AG_PROJECT_ROOT="$_ag_root"

if [ ! -x "$_ag_root/.venv/bin/python" ]; then
  echo "env.sh: no venv at $_ag_root/.venv; run 'make setup' first" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
VIRTUAL_ENV_DISABLE_PROMPT=1 source "$_ag_root/.venv/bin/activate"

export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export FASTDDS_DEFAULT_PROFILES_FILE="${FASTDDS_DEFAULT_PROFILES_FILE:-$_ag_ws/fastdds_loopback.xml}"
# Fast DDS 2.14 (ROS 2 Jazzy's) reads only the FASTRTPS_ name; the FASTDDS_ one is Fast DDS 3's.
# Without it the profile is silently ignored (built-in transports on every interface).
export FASTRTPS_DEFAULT_PROFILES_FILE="$FASTDDS_DEFAULT_PROFILES_FILE"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$((RANDOM % 100 + 1))}"
# Logs of nodes started by hand or by tests stay inside the workspace.
export ROS_LOG_DIR="${ROS_LOG_DIR:-$_ag_ws/log/ros}"
# The colcon build needs the ROS prefix laid out by the wheels inside the venv.
export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:-$VIRTUAL_ENV}"
export CMAKE_PREFIX_PATH="${CMAKE_PREFIX_PATH:-$VIRTUAL_ENV}"
export MPLBACKEND="${MPLBACKEND:-Agg}"

if [ -f "$_ag_ws/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_ag_ws/install/setup.bash"
fi
unset _ag_ws _ag_root
