#!/usr/bin/env bash
# The main job on the bundled default scene (gates): every stage that exists, chained through files.
# Usage: scripts/demo.sh PYTHON OUTDIR
set -euo pipefail
PY=${1:-.venv/bin/python}
OUT=${2:-demo-output}
VW="$PY -m voxwalk.cli"
mkdir -p "$OUT"
have() { $VW --help | grep -qE "^  $1 "; }

echo "== capture: gates scene, trinocular rig, 6 frames"
$VW capture --scene gates --frames 6 --out "$OUT/capture" --overwrite
echo "demo: wrote $OUT/"
