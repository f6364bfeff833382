#!/usr/bin/env bash
# make bench: run every benchmark script under tests/bench/ (they print their figures; they are
# not tests and assert nothing about speed). One benchmark: bash scripts/run_benchmarks.sh NAME
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
unset ROS_DOMAIN_ID
set +u
# shellcheck disable=SC1091
source ros_ws/env.sh
set -u
status=0
for bench in tests/bench/bench_*.py; do
  name="$(basename "$bench" .py)"
  if [ $# -gt 0 ] && [[ "$name" != *"$1"* ]]; then continue; fi
  echo "=== $name (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
  python "$bench" || { echo "=== $name FAILED"; status=1; }
done
exit $status
