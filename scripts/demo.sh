#!/usr/bin/env bash
# The main job on the bundled default scene (gates), then the same views stage by stage, with a
# navigation run beside them (two cores: the navigation run works while the loop runs):
#  1. `voxwalk run --closed-loop`: the online loop (view -> stereo -> 3D grid map -> plan -> step),
#     with Talos walking in PyBullet while it perceives (views from the simulated head);
#  2. `voxwalk run --goal` (in parallel): whole-body navigation to the goal of nav/duck_twist_fold
#     (exact depth; cameras placed from the planned posture, no walk: add --closed-loop to walk it);
#  3. the loop's views chained stage by stage through files: stereo -> map -> plan.
# Usage: scripts/demo.sh PYTHON OUTDIR
set -euo pipefail
PY=${1:-.venv/bin/python}
OUT=${2:-demo-output}
VW="$PY -m voxwalk.cli"
mkdir -p "$OUT"
t0=$(date +%s)

echo "== 2. (in the background) navigation to a goal through a low, narrow opening (duck, twist, fold):"
echo "      whole-body planner, exact depth; log in $OUT/goal.log"
$VW run --scene nav/duck_twist_fold --goal-from-scene --depth gt --out "$OUT/goal" --overwrite --quiet \
  > "$OUT/goal.log" 2>&1 &
nav=$!
trap 'kill $nav 2>/dev/null || true' EXIT

echo "== 1. online loop on the gates scene (paper stereo matcher, Talos walking in PyBullet)"
$VW run --scene gates --out "$OUT/run" --closed-loop --overwrite

echo "== 3. the loop's views, stage by stage through files"
$VW stereo "$OUT/run/capture" --out "$OUT/stereo" --overwrite --quiet
$VW map "$OUT/run/capture" --stereo "$OUT/stereo" --config configs/run/map.yaml --out "$OUT/map" --overwrite --quiet \
  --no-render
# the map's PNG renders (Open3D, ~12 s) beside the plan
$VW map --render "$OUT/map/map.npz" --quiet > "$OUT/map_render.log" 2>&1 &
render=$!
$VW plan "$OUT/map/map.npz" --robot talos --scene gates --config configs/run/plan.yaml --out "$OUT/plan" --overwrite
wait $render || { echo "demo: the map renders failed:"; tail -3 "$OUT/map_render.log"; exit 1; }

if ! wait $nav; then
  echo "demo: the navigation run failed:"; tail -5 "$OUT/goal.log"; exit 1
fi
trap - EXIT
echo "== 2. navigation (finished in the background):"
cat "$OUT/goal.log"
echo "demo: wrote $OUT/ in $(( $(date +%s) - t0 )) s (see $OUT/run/plan.png, $OUT/run/walk/{snapshots.png,video.mp4,result.json}," \
     "$OUT/goal/topview.png, $OUT/goal/summary.json, $OUT/map/*.png, $OUT/plan/plan.png)"
