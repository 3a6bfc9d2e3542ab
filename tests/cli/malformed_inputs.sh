#!/usr/bin/env bash
# Every malformed file in the corpus must give exit status 1 and exactly one `error:` line on
# stderr, never a signal or a usage error.
set -u
cleftplate=$1
corpus=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir "$work/folder.stl"
failures=0 checked=0

expect_input_error() {
  local input=$1
  local status
  "$cleftplate" check "$input" >"$work/out" 2>"$work/err"
  status=$?
  checked=$((checked + 1))
  local errors
  errors=$(grep -c '^error: ' "$work/err")
  if [ "$status" -ne 1 ] || [ "$errors" -ne 1 ] || [ "$(wc -l <"$work/err")" -ne 1 ]; then
    echo "FAIL $(basename "$input"): exit $status, stderr:"
    sed 's/^/    /' "$work/err"
    failures=$((failures + 1))
  else
    echo "ok   $(basename "$input"): $(cat "$work/err")"
  fi
}

for f in "$corpus"/*; do expect_input_error "$f"; done
expect_input_error "$work/does-not-exist.stl"
expect_input_error "$work/folder.stl"

echo "$((checked - failures)) passed, $failures failed"
[ "$failures" -eq 0 ]
