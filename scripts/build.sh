#!/usr/bin/env bash
# Installs the Debian packages (once), then configures and builds the release tree with Ninja.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# Configured every time (seconds): it finds what install-deps just added (the web front end's packages).
cmake --preset release >/dev/null
cmake --build --preset release
