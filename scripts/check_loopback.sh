#!/usr/bin/env bash
# Developer check (not in CI; needs tcpdump and root): run a two-process constraint_msgs exchange
# with the project's environment and fail if any packet is addressed to anything but loopback.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
command -v tcpdump >/dev/null || { echo "check_loopback: needs tcpdump (apt-get install tcpdump)" >&2; exit 2; }
set +u
# shellcheck disable=SC1091
source ros_ws/env.sh
set -u
cap="$(mktemp -d)/dds.pcap"
# Every interface, every IP packet: what the exchange sends anywhere is in the capture.
tcpdump -i any -n -U -w "$cap" ip or ip6 >/dev/null 2>&1 &
dump=$!
sleep 1
constraint_listener --ros-args -p count:=50 >/dev/null 2>&1 &
listener=$!
constraint_talker --ros-args -p count:=100 -p rate_hz:=50.0 >/dev/null 2>&1
wait "$listener" || true
sleep 1
kill "$dump"; wait "$dump" 2>/dev/null || true
total=$(tcpdump -n -r "$cap" 2>/dev/null | wc -l)
outside=$(tcpdump -n -r "$cap" 2>/dev/null \
  | awk '{for (i=1;i<=NF;i++) if ($i==">") {print $(i+1); break}}' \
  | sed -E 's/\.[0-9]+:?$//' | grep -vE '^(127\.|::1$)' | sort | uniq -c || true)
echo "check_loopback: $total packets captured during the exchange (domain $ROS_DOMAIN_ID)"
if [ "$total" -eq 0 ]; then
  echo "check_loopback: FAILED: nothing captured, the check saw no traffic at all" >&2; exit 1
fi
if [ -n "$outside" ]; then
  echo "check_loopback: FAILED: packets addressed outside loopback:" >&2; echo "$outside" >&2; exit 1
fi
echo "check_loopback: OK, every packet was addressed to loopback"
