#!/usr/bin/env bash
# make demo: the paper's IV-A experiment (collision avoidance torso/elbows) with the three
# formulations, headless in lockstep, each node a process over loopback DDS, realistic sensor
# noise; then the comparison table and the plots, from the simulator's ground truth.
# Results go to runs/demo/ and are copied to docs/results/ and the README's "Results" section.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
unset ROS_DOMAIN_ID
set +u
# shellcheck disable=SC1091
source ros_ws/env.sh
set -u
OUT="${DEMO_OUT:-runs/demo}"
SCENARIO=scenarios/iva_collision.yaml
echo "[demo] $SCENARIO with adaptive_gains, velocity_damper, viability (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, loopback DDS)"
runs=()
for formulation in adaptive_gains velocity_damper viability; do
  run_scenario "$SCENARIO" --formulation "$formulation" --out "$OUT/iva_collision_$formulation" --force --no-analysis
  runs+=("$OUT/iva_collision_$formulation")
done
analyze "${runs[@]}" --out "$OUT"
python scripts/publish_results.py "$OUT"
echo "[demo] done: $OUT/results.md, $OUT/*.png; README 'Results' regenerated from them"
