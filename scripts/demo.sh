#!/usr/bin/env bash
# The main job on the bundled default scene (gates), in two forms, then a navigation run:
#  1. `voxwalk run --closed-loop`: the online loop (view -> stereo -> 3D grid map -> plan -> step),
#     with Talos walking in PyBullet while it perceives (views from the simulated head);
#  2. the same views chained stage by stage through files: stereo -> map -> plan;
#  3. `voxwalk run --goal`: whole-body navigation to the goal of nav/offset_opening (exact depth).
# Usage: scripts/demo.sh PYTHON OUTDIR
set -euo pipefail
PY=${1:-.venv/bin/python}
OUT=${2:-demo-output}
VW="$PY -m voxwalk.cli"
mkdir -p "$OUT"

echo "== 1. online loop on the gates scene (paper stereo matcher, Talos walking in PyBullet)"
$VW run --scene gates --out "$OUT/run" --closed-loop --overwrite

echo "== 2. the loop's views, stage by stage through files"
$VW stereo "$OUT/run/capture" --out "$OUT/stereo" --overwrite
$VW map "$OUT/run/capture" --stereo "$OUT/stereo" --config configs/run/map.yaml --out "$OUT/map" --overwrite
$VW plan "$OUT/map/map.npz" --robot talos --scene gates --config configs/run/plan.yaml --out "$OUT/plan" --overwrite
echo "== 3. navigation to a goal through an opening off the start line (whole-body planner, exact depth:"
echo "      with the stereo matcher the navigation suite does not pass yet, see the README)"
$VW run --scene nav/offset_opening --goal-from-scene --depth gt --out "$OUT/goal" --closed-loop --overwrite

echo "demo: wrote $OUT/ (see $OUT/goal/topview.png, $OUT/goal/summary.json, $OUT/run/plan.png, $OUT/run/walk/{snapshots.png,video.mp4,result.json}," \
     "$OUT/map/*.png, $OUT/plan/plan.png)"
