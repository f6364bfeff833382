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
formulations=(adaptive_gains velocity_damper viability)
for formulation in "${formulations[@]}"; do
  runs+=("$OUT/${NAME}_$formulation")
done
t0=$(date +%s.%N)
# one run per formulation, each with its own nodes, the next run's nodes starting during the
# current one (run_scenario --formulation a,b,c)
run_scenario "$SCENARIO" --formulation "$(IFS=,; echo "${formulations[*]}")" \
  --out "$OUT/${NAME}_{formulation}" --force --no-analysis
t1=$(date +%s.%N)
analyze "${runs[@]}" --out "$OUT" --video --video-size "${DEMO_VIDEO_SIZE:-640x480}"
t2=$(date +%s.%N)
# the runs' speed against the simulated time (start-up and the recorder's finish included)
python - "$SCENARIO" "${#formulations[@]}" "$t0" "$t1" "$t2" <<'PY'
import sys
from controller_pkg.scenario import load_scenario
scenario, runs, t0, t1, t2 = sys.argv[1], int(sys.argv[2]), *map(float, sys.argv[3:])
sim = runs * load_scenario(scenario).duration
print(f"[demo] {runs} runs: {sim:.1f} s simulated in {t1 - t0:.1f} s wall "
      f"({sim / (t1 - t0):.2f}x real time, lockstep, start-up included); "
      f"analysis and videos {t2 - t1:.1f} s")
PY
echo "[demo] done: $OUT/results.md, $OUT/*.png, videos $OUT/${NAME}_*.{mp4,gif} and $OUT/side_by_side.*"
echo "[demo] 'make results' publishes the table and plots into docs/results/ and the README"
