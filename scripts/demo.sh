#!/usr/bin/env bash
# make demo: the largest end-to-end run that exists today.
# For now (until the scenarios issue lands) two nodes in separate processes exchange
# constraint_msgs over loopback DDS: constraint_talker publishes constraint states, controller
# status and bound commands; constraint_listener counts and prints them.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
unset ROS_DOMAIN_ID
set +u
# shellcheck disable=SC1091
source ros_ws/env.sh
set -u
echo "[demo] interim demo: two processes exchanging constraint_msgs (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, loopback DDS)"
constraint_listener --ros-args -p count:=100 &
listener=$!
constraint_talker --ros-args -p count:=150 -p rate_hz:=50.0
wait "$listener"
