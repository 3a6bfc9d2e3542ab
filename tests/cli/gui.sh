#!/usr/bin/env bash
# The web GUI in a real browser (tests/web/gui_test.mjs), against `cleftplate serve`: upload a
# phantom, set the buccal extension to 1 mm, design, see the checks green, download the STL; the
# review of a scan in inches, of a bilateral cast and of a cleft palate.
# The screenshot is kept in ARTIFACTS (gui.png).
set -u
cleftplate=$1
artifacts=$2
here=$(dirname "$0")
source "$here/common.sh"
source "$here/serve_common.sh"
"$cleftplate" phantom --type uclp --side left --seed 5 --triangles 30000 -o "$work/scan.stl" >/dev/null
# Two more scans for the pictures of the landmark review: a bilateral cast and a cleft palate.
"$cleftplate" phantom --type bclp --cast-base --seed 6 --triangles 30000 --pose random -o "$work/bclp.stl" >/dev/null
"$cleftplate" phantom --type cp --seed 7 --triangles 30000 --pose random -o "$work/cp.stl" >/dev/null
# And the first scan in inches, which the review asks the units of.
python3 "$here/scale_stl.py" "$work/scan.stl" "$(python3 -c "print(1 / 25.4)")" "$work/inches.stl"
start_server "$work/server.log" --data-dir "$work/data"
expect "the server starts and prints its address" '[ -n "$url" ]'
node "$here/../web/gui_test.mjs" "$url" "$work/scan.stl" "$work/browser" "$work/inches.stl" "$work/bclp.stl" "$work/cp.stl"; status=$?
expect "the browser test passes" '[ $status -eq 0 ]'
"$cleftplate" check "$work/browser/plate.stl" >"$work/check.txt"; status=$?
expect "the downloaded plate parses and is printable" '[ $status -eq 0 ] && grep -q "printable" "$work/check.txt"'
mkdir -p "$artifacts"
cp "$work/browser/"*.png "$artifacts/" 2>/dev/null
expect "a screenshot was saved" '[ -s "$artifacts/gui.png" ]'
stop_server
expect "SIGTERM stops the server cleanly" '[ $server_status -eq 0 ]'

# The reviewed landmark set as an annotated scan, ready for `train --data`.
"$cleftplate" export-annotations --data-dir "$work/data" -o "$work/annotations" >"$work/export.out"; status=$?
expect "export-annotations writes the one reviewed scan with its landmarks, its review and a CleftMeter file" \
  '[ $status -eq 0 ] && grep -q "^1 annotated scan" "$work/export.out" && [ $(ls "$work/annotations"/*.stl | wc -l) -eq 1 ] && python3 -c "
import json,glob,sys
a=json.load(open(glob.glob(\"$work/annotations/*.json\")[0]))
ok=a[\"cleft\"][\"type\"]==\"uclp\" and len(a[\"landmarks\"])==7 and a[\"landmark_review\"][\"canine_left\"][\"source\"]==\"clinician\"
sys.exit(0 if ok else 1)" && grep -q "^P'"'"'" "$work/annotations/"*.txt'
"$cleftplate" export-annotations --data-dir "$work/nothing-here" -o "$work/none" 2>"$work/err"; status=$?
expect "a folder without a case store is refused" '[ $status -eq 1 ] && grep -q "^error:" "$work/err"'

# A scan the network refuses (the server runs an untrained network): every landmark placed by
# clicking, and a printable plate from them.
"$cleftplate" train -o "$work/untrained.pt" --scans 2 --validation 1 --epochs 1 --width 8 --blocks 1 --local-width 8 \
  --local-blocks 1 --min-triangles 8000 --max-triangles 8000 >/dev/null
"$cleftplate" phantom --type uclp --side left --seed 8 --triangles 30000 -o "$work/refused.stl" --truth "$work/refused.json" >/dev/null
start_server "$work/server2.log" --data-dir "$work/data2" --network "$work/untrained.pt"
node "$here/../web/review_test.mjs" "$url" "$work/refused.stl" "$work/refused.json" "$work/browser2"; status=$?
expect "the review test passes: a refused scan gets its plate from landmarks placed by hand" '[ $status -eq 0 ]'
cp "$work/browser2/"*.png "$artifacts/" 2>/dev/null
stop_server
finish
