#!/usr/bin/env bash
# README command 1: install, build, and run cleftplate on the built-in demo.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
echo
./build/release/cleftplate check assets/demo/shell.stl
