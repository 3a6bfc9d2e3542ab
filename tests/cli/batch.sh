#!/usr/bin/env bash
# `cleftplate batch` as a user runs it: a folder with two scans and one broken file.
set -u
cleftplate=$1
source "$(dirname "$0")/common.sh"
mkdir -p "$work/in"
"$cleftplate" phantom --type bclp --cast-base --seed 51 --triangles 40000 --pose random -o "$work/in/first.stl" >/dev/null
"$cleftplate" phantom --type uclp --side left --seed 52 --triangles 40000 --pose random -o "$work/in/second.ply" >/dev/null
echo "solid broken" >"$work/in/broken.stl"
echo "not a scan" >"$work/in/notes.txt"
"$cleftplate" batch "$work/in" -o "$work/out" --jobs 2 >"$work/stdout" 2>"$work/stderr"; status=$?
expect "one failed scan makes the batch exit 1, the others are still designed" '[ $status -eq 1 ]'
expect "a progress line per scan" '[ $(grep -c "^\[[0-9]/3\]" "$work/stdout") -eq 3 ]'
expect "each good scan has its plate and reports" \
  '[ -s "$work/out/first/plate.stl" ] && [ -s "$work/out/first/report.html" ] && [ -s "$work/out/second/report.json" ]'
expect "the summary table has a header and a row per scan (not the .txt)" '[ $(wc -l <"$work/out/summary.csv") -eq 4 ]'
expect "the types were found" 'grep -q "^first.stl,bclp,," "$work/out/summary.csv" && grep -q "^second.ply,uclp,left," "$work/out/summary.csv"'
expect "the broken file has its error in its row" 'grep -q "^broken.stl,,,no,.*," "$work/out/summary.csv" && python3 -c "
import json,sys
rows={r[\"file\"]: r for r in json.load(open(\"$work/out/summary.json\"))[\"scans\"]}
sys.exit(0 if rows[\"broken.stl\"][\"error\"] and rows[\"first.stl\"][\"error\"] is None else 1)"'
mkdir -p "$work/empty"
"$cleftplate" batch "$work/empty" -o "$work/none" 2>"$work/err"; status=$?
expect "a folder without scans is refused" '[ $status -eq 1 ] && grep -q "no scan" "$work/err"'
finish
