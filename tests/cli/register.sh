#!/usr/bin/env bash
# `cleftplate register` as a user runs it.
set -u
cleftplate=$1
source "$(dirname "$0")/common.sh"
"$cleftplate" phantom --type bclp --seed 3 --triangles 30000 --pose random -o "$work/scan.stl" --truth "$work/truth.json" >/dev/null
"$cleftplate" register "$work/scan.stl" --landmarks "$work/truth.json" --type bclp --buccal-extension 1 -o "$work/reg.ply" >"$work/out"; status=$?
expect "register exits 0" '[ $status -eq 0 ]'
expect "the registered template keeps its regions" 'head -c 2000 "$work/reg.ply" | grep -q "property uchar region"'
expect "the per-stage timing is printed" 'grep -q "factorization" "$work/out"'
"$cleftplate" check "$work/reg.ply" >/dev/null; status=$?
expect "the registered template is a surface, not a solid (exit 3)" '[ $status -eq 3 ]'
echo '{"landmarks": {"incisal": [0, 0, 0]}}' >"$work/one.json"
"$cleftplate" register "$work/scan.stl" --landmarks "$work/one.json" --type bclp -o "$work/bad.ply" 2>"$work/err"; status=$?
expect "one landmark is refused with one error line" '[ $status -eq 1 ] && [ $(grep -c "^error:" "$work/err") -eq 1 ] && [ ! -e "$work/bad.ply" ]'
echo '{"landmarks": {"nose": [0, 0, 0]}}' >"$work/unknown.json"
"$cleftplate" register "$work/scan.stl" --landmarks "$work/unknown.json" --type bclp -o "$work/bad.ply" 2>"$work/err"; status=$?
expect "an unknown landmark name is refused" '[ $status -eq 1 ] && grep -q "unknown landmark" "$work/err"'
echo 'not json' >"$work/garbage.json"
"$cleftplate" register "$work/scan.stl" --landmarks "$work/garbage.json" --type bclp -o "$work/bad.ply" 2>"$work/err"; status=$?
expect "a broken landmark file is refused" '[ $status -eq 1 ] && grep -q "^error:" "$work/err"'
"$cleftplate" register "$work/scan.stl" --landmarks "$work/truth.json" --type uclp -o "$work/bad.ply" 2>"$work/err"; status=$?
expect "uclp without a side is refused" '[ $status -eq 1 ]'
finish
