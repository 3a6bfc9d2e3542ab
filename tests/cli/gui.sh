#!/usr/bin/env bash
# The web GUI in a real browser (tests/web/gui_test.mjs), against `cleftplate serve`: upload a
# phantom, set the buccal extension to 1 mm, design, see the checks green, download the STL.
# The screenshot is kept in ARTIFACTS (gui.png).
set -u
cleftplate=$1
artifacts=$2
here=$(dirname "$0")
source "$here/common.sh"
source "$here/serve_common.sh"
"$cleftplate" phantom --type uclp --side left --seed 5 --triangles 30000 -o "$work/scan.stl" >/dev/null
start_server "$work/server.log" --data-dir "$work/data"
expect "the server starts and prints its address" '[ -n "$url" ]'
node "$here/../web/gui_test.mjs" "$url" "$work/scan.stl" "$work/browser"; status=$?
expect "the browser test passes" '[ $status -eq 0 ]'
"$cleftplate" check "$work/browser/plate.stl" >"$work/check.txt"; status=$?
expect "the downloaded plate parses and is printable" '[ $status -eq 0 ] && grep -q "printable" "$work/check.txt"'
mkdir -p "$artifacts"
cp "$work/browser/"*.png "$artifacts/" 2>/dev/null
expect "a screenshot was saved" '[ -s "$artifacts/gui.png" ]'
stop_server
expect "SIGTERM stops the server cleanly" '[ $server_status -eq 0 ]'
finish
