#!/usr/bin/env bash
# The whole command as a user runs it: `cleftplate design` on phantoms of 50k, 150k and 400k
# triangles (the network finds the landmarks), everything included (start, load, landmarks,
# registration, plate, checks, writing the outputs), several runs each. Prints every run: wall
# seconds and peak memory from /usr/bin/time -v, the stages from report.json, and within them
# (timings_within_s) the scan's search structures, the network's operators and NICP's split.
#   bash bench/design_command.sh [build/release] [runs]
set -euo pipefail
build=${1:-build/release}
runs=${2:-5}
exe="$build/cleftplate"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "| triangles | run | wall s | peak MiB | load | landmarks | (scan index | operators) | registration | (solves | correspondences | factorization | solve) | plate | checks | outputs+start |"
echo "|-----------|-----|--------|----------|------|-----------|-------------|------------|--------------|---------|-----------------|---------------|--------|-------|--------|---------------|"
for n in 50000 150000 400000; do
  "$exe" phantom --type uclp --side left --cast-base --seed 7 --noise 0.03 --triangles "$n" -o "$work/scan-$n.stl" >/dev/null
  for r in $(seq 1 "$runs"); do
    /usr/bin/time -v "$exe" design "$work/scan-$n.stl" -o "$work/out-$n" >/dev/null 2>"$work/time.txt" || true
    wall=$(awk -F': ' '/Elapsed \(wall clock\)/ {split($2, t, ":"); print t[1] * 60 + t[2]}' "$work/time.txt")
    peak=$(awk -F': ' '/Maximum resident set size/ {printf "%.0f", $2 / 1024}' "$work/time.txt")
    python3 - "$work/out-$n/report.json" "$n" "$r" "$wall" "$peak" <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
t, w = report["timings_s"], report["timings_within_s"]
n, r, wall, peak = sys.argv[2:]
rest = float(wall) - t["total"]
nicp = w["nicp"]
print(f"| {n} | {r} | {float(wall):.2f} | {peak} | {t['load']:.2f} | {t['landmarks']:.2f} | {w['scan_index']:.2f} | "
      f"{w['network']['operators']:.2f} | {t['registration']:.2f} | {nicp['solves']} | {nicp['correspondences']:.2f} | "
      f"{nicp['factorization']:.2f} | {nicp['solve']:.2f} | {t['plate']:.2f} | {t['checks']:.2f} | {rest:.2f} |")
PY
  done
done
