#!/usr/bin/env bash
# The end-to-end table: automatic design of phantoms of 50k, 150k and 400k triangles, per stage
# and with the peak memory, one process per size.
#   bash bench/design_table.sh [build/release]
set -euo pipefail
build=${1:-build/release}
echo "| triangles | style     | load  | landmarks | registration | plate | checks | total | peak MiB | plate |"
echo "|-----------|-----------|-------|-----------|--------------|-------|--------|-------|----------|-------|"
for n in 50000 150000 400000; do "$build/bench/bench_design" "$n" intraoral; done
"$build/bench/bench_design" 150000 cast
