#!/usr/bin/env bash
# Builds if needed and runs the whole test suite (ctest: unit, CLI, integration, real data).
#   scripts/test.sh                 the suite, in $HFC_BUILD_DIR (default build/)
#   scripts/test.sh --sanitizers    the unit tests built with AddressSanitizer and
#                                   UndefinedBehaviorSanitizer, in ${HFC_BUILD_DIR}-san
# Extra arguments after -- go to ctest (e.g. -- -R key).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${HFC_BUILD_DIR:-$ROOT/build}
JOBS=${HFC_JOBS:-$(nproc)}
mode=all
if [ "${1:-}" = "--sanitizers" ]; then mode=san; shift; fi
if [ "${1:-}" = "--" ]; then shift; fi

if ! "$ROOT/scripts/install-deps.sh" --check >/dev/null; then
  echo "test: some packages are missing; run scripts/install-deps.sh first:" >&2
  "$ROOT/scripts/install-deps.sh" --check >&2 || true
  exit 1
fi

if [ $mode = san ]; then
  SAN=${BUILD%/}-san
  HFC_BUILD_DIR=$SAN HFC_CMAKE_ARGS="-DHFC_ENABLE_ASAN=ON -DHFC_ENABLE_UBSAN=ON ${HFC_CMAKE_ARGS:-}" \
    "$ROOT/scripts/build.sh" >/dev/null
  # halt_on_error so that a UBSan report fails the test instead of scrolling by.
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  exec ctest --test-dir "$SAN" -L unit -j "$JOBS" --output-on-failure "$@"
fi

"$ROOT/scripts/build.sh" >/dev/null
exec ctest --test-dir "$BUILD" -j "$JOBS" --output-on-failure "$@"
