#!/usr/bin/env bash
# make demo: the paper's IV-A experiment (collision avoidance torso/elbows) with the three
# formulations, headless in lockstep, each node a process over loopback DDS, realistic sensor
# noise; then the comparison table, the plots and the videos (one per formulation and one side
# by side), from the simulator's ground truth.
# Everything goes under runs/ (DEMO_OUT, default runs/demo); nothing tracked by git changes.
# `make results` copies the table and plots into docs/results/ and the README.
# DEMO_SCENARIO: another scenario file; DEMO_VIDEO_SIZE: WxH of one run's image (640x480).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
unset ROS_DOMAIN_ID
set +u
# shellcheck disable=SC1091
source ros_ws/env.sh
set -u
OUT="${DEMO_OUT:-runs/demo}"
SCENARIO="${DEMO_SCENARIO:-scenarios/iva_collision.yaml}"
NAME="$(basename "$SCENARIO" .yaml)"
echo "[demo] $SCENARIO with adaptive_gains, velocity_damper, viability (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, loopback DDS)"
runs=()
for formulation in adaptive_gains velocity_damper viability; do
  run_scenario "$SCENARIO" --formulation "$formulation" --out "$OUT/${NAME}_$formulation" --force --no-analysis
  runs+=("$OUT/${NAME}_$formulation")
done
analyze "${runs[@]}" --out "$OUT" --video --video-size "${DEMO_VIDEO_SIZE:-640x480}"
echo "[demo] done: $OUT/results.md, $OUT/*.png, videos $OUT/${NAME}_*.{mp4,gif} and $OUT/side_by_side.*"
echo "[demo] 'make results' publishes the table and plots into docs/results/ and the README"
