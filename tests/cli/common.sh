# Shared by the CLI tests: `expect DESCRIPTION CONDITION` counts, `finish` prints the closing line
# and sets the exit status. A scratch folder is in $work.
failures=0 passed=0
expect() {
  if eval "$2"; then passed=$((passed + 1)); else echo "FAIL: $1"; failures=$((failures + 1)); fi
}
finish() {
  echo "$passed passed, $failures failed"
  [ "$failures" -eq 0 ]
}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
