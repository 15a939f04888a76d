#!/usr/bin/env bash
# The main job on the bundled default scene (gates), in two forms:
#  1. `voxwalk run`: the online loop (view -> stereo -> 3D grid map -> plan -> step, repeated);
#  2. the same views chained through files: stereo -> map -> plan -> walk (PyBullet).
# Usage: scripts/demo.sh PYTHON OUTDIR
set -euo pipefail
PY=${1:-.venv/bin/python}
OUT=${2:-demo-output}
VW="$PY -m voxwalk.cli"
mkdir -p "$OUT"
have() { $VW --help 2>/dev/null | grep -qE "^  $1 "; }

echo "== 1. online loop on the gates scene (paper stereo matcher, Talos)"
$VW run --scene gates --out "$OUT/run" --overwrite

echo "== 2. the loop's views, stage by stage through files"
$VW stereo "$OUT/run/capture" --out "$OUT/stereo" --overwrite
$VW map "$OUT/run/capture" --stereo "$OUT/stereo" --config configs/run/map.yaml --out "$OUT/map"
$VW plan "$OUT/map/map.npz" --robot talos --scene gates --config configs/run/plan.yaml --out "$OUT/plan"
if have walk; then
  echo "== 3. Talos walks the online plan in PyBullet"
  $VW walk "$OUT/run/plan.json" --scene gates --out "$OUT/walk"
fi
echo "demo: wrote $OUT/ (see $OUT/run/plan.png, $OUT/map/*.png, $OUT/plan/plan.png, $OUT/walk/)"
