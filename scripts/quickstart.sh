#!/usr/bin/env bash
# The main job: installs dependencies, builds sdv_quickstart, runs it (Pendulum, SDV vs SDV-n).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
BUILD=${BUILD_DIR:-build}
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release "${launcher[@]}"
cmake --build "$BUILD" -j"$(nproc)" --target sdv_quickstart
"$BUILD/examples/sdv_quickstart" --out quickstart_out "$@"
