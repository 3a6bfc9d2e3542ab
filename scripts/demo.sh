#!/usr/bin/env bash
# README command 1: install, build, and design a plate for the built-in demo scan (a synthetic
# newborn cast with a left unilateral cleft): the network finds its landmarks, type and side.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
cleftplate=./build/release/cleftplate
out=build/demo
mkdir -p "$out"
echo
"$cleftplate" phantom --type uclp --side left --cast-base --seed 7 --noise 0.03 -o "$out/scan.stl" --truth "$out/truth.json"
status=0
"$cleftplate" design "$out/scan.stl" -o "$out/plate" || status=$?
[ "$status" -eq 0 ] || [ "$status" -eq 3 ]  # 3: designed, but flagged by the checks
echo
"$cleftplate" check "$out/plate/plate.stl" || true
echo
echo "Plate: $out/plate/plate.stl   Report: $out/plate/report.html"
