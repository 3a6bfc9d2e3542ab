#!/usr/bin/env bash
# Installs every Debian package cleftplate builds, tests or runs with (DESIGN.md §5).
# Idempotent: packages already present are skipped, and `apt-get update` runs at most once.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)

packages=(
  build-essential cmake ninja-build ccache pkg-config git
  clang libclang-rt-14-dev            # libFuzzer harness and sanitizers
  libeigen3-dev                       # linear algebra
  libcgal-dev libgmp-dev libmpfr-dev libboost-dev   # robust geometry
  libsuitesparse-dev                  # CHOLMOD
  libspectra-dev                      # eigenpairs
  libnanoflann-dev                    # kNN
  libtorch-dev                        # landmark network
  libopenblas0-pthread                # a fast BLAS under libtorch (the reference BLAS is ~10x slower)
  libtbb-dev                          # threads
  libcli11-dev libspdlog-dev libfmt-dev nlohmann-json3-dev libcpp-httplib-dev
  libsqlite3-dev                      # case store of the web GUI
  libgtest-dev libgmock-dev libbenchmark-dev
  chromium                            # browser tests of report.html and the web GUI
  curl                                # the server tests talk HTTP with it
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

# The web front end (three.js, vite, and playwright-core for the browser test; pinned in
# web/package-lock.json) comes from npm; Debian's nodejs and npm are installed only when the
# machine has no npm of its own.
command -v npm >/dev/null 2>&1 || missing+=(nodejs npm)

install_web() {
  local m="$root/web/node_modules"
  if [ ! -f "$m/three/build/three.min.js" ] || [ ! -f "$m/vite/package.json" ] || [ ! -f "$m/playwright-core/package.json" ]; then
    echo "install-deps: npm ci (web front end)"
    (cd "$root/web" && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
  fi
}

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  install_web
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
install_web
echo "install-deps: done"
