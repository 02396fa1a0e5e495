#!/usr/bin/env bash
# Configures (once) and builds hifecap into the one build folder:
#   $HFC_BUILD_DIR, default build/ in the checkout.
# Extra CMake arguments: HFC_CMAKE_ARGS="-DHFC_DATA_DIR=/data ...". Under CI (CI=true) warnings
# are errors. Prints the bin folder on the last line of stdout, so callers can capture it.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${HFC_BUILD_DIR:-$ROOT/build}
JOBS=${HFC_JOBS:-$(nproc)}
args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo)
if [ "${CI:-}" = "true" ]; then args+=(-DHFC_WERROR=ON); fi
# shellcheck disable=SC2206
args+=(${HFC_CMAKE_ARGS:-})
if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  cmake -S "$ROOT" -B "$BUILD" "${args[@]}" >&2
fi
cmake --build "$BUILD" -j "$JOBS" >&2
echo "$BUILD/bin"
