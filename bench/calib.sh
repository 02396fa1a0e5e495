#!/usr/bin/env bash
# Benchmark of the calibration tools (acceptance criterion 7), in one run:
#  1. hfc-calib intrinsics on OpenCV's sample photos (13 x 640x480, 9x6 corners, --fix-aspect)
#     against OpenCV's own calibrateCamera flow on the same images (bench/calib_opencv_flow.c:
#     findChessboardCorners + cornerSubPix 11x11 + calibrateCamera through the raw shim
#     functions, one thread), printing both times and their ratio. hfc-calib's time is that of
#     the whole command (process start, detection, solve, the three output files); it runs
#     once with --threads 1 (the fair comparison) and once with all cores.
#  2. the 8-camera bundle adjustment of hfc-calib extrinsics (bench/calib_ba.sh, same REPS).
#   bench/calib.sh [REPS]      default 3 repetitions; the minimum is reported
# Environment: HFC_DATA_DIR (default ../shared/data), HFC_BUILD_DIR (built when missing), CC.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
REPS=${1:-3}
DATA=${HFC_DATA_DIR:-$ROOT/../shared/data}
PHOTOS=$DATA/opencv_chessboard_calib
[ -d "$PHOTOS" ] || { echo "calib.sh: $PHOTOS not found (set HFC_DATA_DIR)" >&2; exit 1; }
BIN=$("$ROOT/scripts/build.sh" | tail -1)
BUILD=$(dirname "$BIN")
LIB=$BUILD/libcommon/libhfc_common.a
FLOW=$BUILD/bench/calib_opencv_flow
mkdir -p "$(dirname "$FLOW")"
# shellcheck disable=SC2046
${CC:-cc} -std=c11 -O2 -fopenmp -D_GNU_SOURCE -I"$ROOT/libcommon" "$ROOT/bench/calib_opencv_flow.c" \
  "$LIB" $(pkg-config --libs opencv4) -lOpenImageIO -lOpenImageIO_Util -lpng -lstdc++ -lm -o "$FLOW"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

# bench_time LABEL CMD...: runs CMD REPS times; prints and stores (in LAST_S) the minimum seconds.
LAST_S=0
bench_time() {
  local label=$1 best="" t0 t1 s
  shift
  for _ in $(seq "$REPS"); do
    t0=$(date +%s.%N)
    "$@" >"$TMP/out.txt" 2>"$TMP/err.txt" || { echo "calib.sh: $label failed: $(cat "$TMP/err.txt")" >&2; exit 1; }
    t1=$(date +%s.%N)
    s=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.3f", b - a}')
    if [ -z "$best" ] || awk -v s="$s" -v b="$best" 'BEGIN{exit !(s < b)}'; then best=$s; fi
  done
  LAST_S=$best
  printf '%-44s %8.3f s   (%s)\n' "$label" "$best" "$(head -1 "$TMP/out.txt")"
}

IMGS=("$PHOTOS"/left*.jpg)
echo "calibration benchmark, $(nproc) cores, minimum of $REPS runs"
bench_time "OpenCV calibrateCamera flow (1 thread)" env OMP_NUM_THREADS=1 "$FLOW" 9 6 0.025 "${IMGS[@]}"
base=$LAST_S
bench_time "hfc-calib intrinsics --threads 1" "$BIN/hfc-calib" intrinsics --pattern chessboard \
  --cols 9 --rows 6 --square 0.025 --fix-aspect --threads 1 -o "$TMP/cam" "${IMGS[@]}"
one=$LAST_S
bench_time "hfc-calib intrinsics (all cores)" "$BIN/hfc-calib" intrinsics --pattern chessboard \
  --cols 9 --rows 6 --square 0.025 --fix-aspect -o "$TMP/cam" "${IMGS[@]}"
all=$LAST_S
awk -v b="$base" -v o="$one" -v a="$all" \
  'BEGIN{printf "ratio hfc-calib / OpenCV flow: %.2f (1 thread), %.2f (all cores)\n", o / b, a / b}'
# 2. The 8-camera bundle adjustment.
BENCH_DIR=$TMP/ba "$ROOT/bench/calib_ba.sh" "$REPS"
