#!/usr/bin/env bash
# Installs the Debian packages (once), then configures and builds the release tree with Ninja.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
[ -f build/release/build.ninja ] || cmake --preset release >/dev/null
cmake --build --preset release
