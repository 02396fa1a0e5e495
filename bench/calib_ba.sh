#!/usr/bin/env bash
# Benchmark: the 8-camera bundle adjustment of hfc-calib extrinsics (criterion 7 of issue 4).
# The board sequence is the unit test's rendered ring (8 cameras 512x512, 24 frames of a
# 9 x 6 chessboard near the ring centre; test_extrinsics_render --render-board), so that the cameras
# share board frames. Prints the detection + whole-command wall time and the bundle adjustment's
# own time (both stages, as hfc-calib reports it), best of REPEAT runs.
#   bench/calib_ba.sh [REPEAT]          default 3
# Environment: HFC_BUILD_DIR (tools; built when missing), BENCH_DIR (default bench-out/calib_ba).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
REPEAT=${1:-3}
BIN=$("$ROOT/scripts/build.sh" | tail -1)
GEN=$BIN/../tests/test_extrinsics_render
[ -x "$GEN" ] || { echo "calib_ba: $GEN missing (build the tests)" >&2; exit 1; }
W=${BENCH_DIR:-$ROOT/bench-out/calib_ba}
rm -rf "$W"; mkdir -p "$W"
"$GEN" --render-board "$W/board" >/dev/null
best_ba=""; best_all=""
for i in $(seq "$REPEAT"); do
  t0=$(date +%s.%N)
  "$BIN/hfc-calib" extrinsics --pattern chessboard --cols 9 --rows 6 --square 0.10 \
    --intrinsics "$W/board/calib" --refine-intrinsics --world-board 1 -o "$W/out" "$W/board" \
    >"$W/log.txt"
  t1=$(date +%s.%N)
  ba=$(sed -n 's/^bundle adjustment: \([0-9.]*\) s.*/\1/p' "$W/log.txt")
  all=$(echo "$t0 $t1" | awk '{printf "%.3f", $2 - $1}')
  best_ba=$(echo "$ba ${best_ba:-$ba}" | awk '{print ($1 < $2) ? $1 : $2}')
  best_all=$(echo "$all ${best_all:-$all}" | awk '{print ($1 < $2) ? $1 : $2}')
done
obs=$(sed -n 's/.* views, \([0-9]*\) observations.*/\1/p' "$W/log.txt")
echo "calib_ba: 8 cameras 512x512, 24 frames, $obs corners ($(nproc) cores)"
echo "  hfc-calib extrinsics (detection + BA + outputs): ${best_all} s"
echo "  8-camera bundle adjustment (Ceres, 2 stages):    ${best_ba} s"
