#!/usr/bin/env bash
# `cleftplate check` on the demo assets: exit status, text and JSON output.
set -u
cleftplate=$1
assets=$2
source "$(dirname "$0")/common.sh"

"$cleftplate" check "$assets/shell.stl" >"$work/text"; status=$?
expect "a closed 2 mm shell is printable (exit 0)" '[ $status -eq 0 ]'
expect "text report says printable" 'grep -q ": printable" "$work/text"'

"$cleftplate" check --json "$assets/shell.stl" >"$work/json"; status=$?
expect "--json exits 0" '[ $status -eq 0 ]'
expect "JSON says printable and closed" 'grep -q "\"printable\": true" "$work/json" && grep -q "\"closed\": true" "$work/json"'

"$cleftplate" check "$assets/open-shell.stl" >"$work/open"; status=$?
expect "an open surface is not printable (exit 3)" '[ $status -eq 3 ]'
expect "the open surface's problem is named" 'grep -q "not closed" "$work/open"'

"$cleftplate" --version >"$work/version"; status=$?
expect "--version exits 0 and names the program" '[ $status -eq 0 ] && grep -q "^cleftplate [0-9]" "$work/version"'
"$cleftplate" help check >"$work/help"; status=$?
expect "help check describes --json" '[ $status -eq 0 ] && grep -q -- "--json" "$work/help"'
"$cleftplate" check >/dev/null 2>&1; status=$?
expect "a missing argument is a usage error (exit 2)" '[ $status -eq 2 ]'
"$cleftplate" frobnicate >/dev/null 2>&1; status=$?
expect "an unknown command is a usage error (exit 2)" '[ $status -eq 2 ]'
"$cleftplate" help frobnicate >/dev/null 2>&1; status=$?
expect "help for an unknown command is a usage error (exit 2)" '[ $status -eq 2 ]'

finish
