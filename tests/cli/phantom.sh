#!/usr/bin/env bash
# `cleftplate phantom` and `cleftplate picture` as a user runs them.
set -u
cleftplate=$1
source "$(dirname "$0")/common.sh"

"$cleftplate" phantom --type uclp --side right --seed 4 --triangles 20000 --noise 0.05 --pose random \
  -o "$work/a.stl" --truth "$work/a.json" >/dev/null; status=$?
expect "phantom exits 0" '[ $status -eq 0 ]'
"$cleftplate" phantom --type uclp --side right --seed 4 --triangles 20000 --noise 0.05 --pose random \
  -o "$work/b.stl" >/dev/null
expect "the same seed gives the same file" 'cmp -s "$work/a.stl" "$work/b.stl"'
"$cleftplate" phantom --type uclp --side right --seed 5 --triangles 20000 -o "$work/c.stl" >/dev/null
expect "another seed gives another scan" '! cmp -s "$work/a.stl" "$work/c.stl"'
expect "the truth names the cleft" 'grep -q "\"type\": \"uclp\"" "$work/a.json" && grep -q "\"side\": \"right\"" "$work/a.json"'
expect "the truth has the right-side cleft landmarks" 'grep -q cleft_right_medial "$work/a.json" && ! grep -q cleft_left_medial "$work/a.json"'
expect "the truth has a pose" 'grep -q "\"pose\"" "$work/a.json"'
"$cleftplate" check "$work/a.stl" >/dev/null; status=$?
expect "an intraoral phantom is open: not printable (exit 3)" '[ $status -eq 3 ]'
"$cleftplate" phantom --type bclp --cast-base --seed 2 --triangles 20000 -o "$work/cast.ply" >/dev/null
"$cleftplate" check "$work/cast.ply" >"$work/cast.txt"; status=$?
expect "a cast phantom is a closed, printable solid (exit 0)" '[ $status -eq 0 ]'
"$cleftplate" picture "$work/cast.ply" -o "$work/cast.png" --landmarks "$work/a.json" --size 200; status=$?
expect "picture writes a PNG" '[ $status -eq 0 ] && head -c 8 "$work/cast.png" | grep -q PNG'
"$cleftplate" phantom --family sculpted --type uclp --side left --cast-base --seed 3 --triangles 20000 \
  -o "$work/s.stl" --truth "$work/s.json" >/dev/null; status=$?
expect "a sculpted-family cast exits 0" '[ $status -eq 0 ]'
expect "its truth names its family and the left cleft's landmarks" \
  'grep -q "\"family\": \"sculpted\"" "$work/s.json" && grep -q cleft_left_lateral "$work/s.json"'
expect "it is another scan than the first family's of the same options" '! cmp -s "$work/s.stl" "$work/cast.stl"'
"$cleftplate" check "$work/s.stl" >/dev/null; status=$?
expect "a sculpted cast is a closed, printable solid (exit 0)" '[ $status -eq 0 ]'
"$cleftplate" phantom --family clay --type cp -o "$work/x.stl" 2>/dev/null; status=$?
expect "an unknown family is a usage error (exit 2)" '[ $status -eq 2 ] && [ ! -e "$work/x.stl" ]'
"$cleftplate" phantom --type uclp -o "$work/x.stl" 2>"$work/err"; status=$?
expect "uclp without a side is refused with one error line" '[ $status -eq 1 ] && grep -q "^error: .*--side" "$work/err"'
expect "and leaves no file behind" '[ ! -e "$work/x.stl" ]'
"$cleftplate" phantom --type xyz -o "$work/x.stl" 2>/dev/null; status=$?
expect "an unknown type is a usage error (exit 2)" '[ $status -eq 2 ]'
"$cleftplate" phantom --type cp --triangles 10 -o "$work/x.stl" 2>/dev/null; status=$?
expect "an absurd triangle count is a usage error (exit 2)" '[ $status -eq 2 ]'
"$cleftplate" phantom --type cp -o "$work/x.xyz" 2>/dev/null; status=$?
expect "an unknown output format is refused (exit 1)" '[ $status -eq 1 ] && [ ! -e "$work/x.xyz" ]'

finish
