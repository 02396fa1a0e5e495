#!/usr/bin/env bash
# Benchmark: hfc-synth's full preset (12 cameras, 512x512, 3x3 SSAA), seconds per frame per
# camera. Two runs that differ only in their frame count (2 and 2 + N) cancel the fixed costs
# (start-up, loading the actor, baking the albedo, calibration files):
#   per camera-frame = (t(2 + N) - t(2)) / (N * cameras)
#   bench/synth.sh [N] [THREADS]        defaults: N = 10 frames, threads = all cores
# Environment: HFC_BUILD_DIR (tools; built when missing), BENCH_DIR (work folder, default
# bench-out/synth), HFC_DATA_DIR (assets; else the build's default).
# Target: >= 1 frame per second per camera, i.e. <= 1 s per camera-frame.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
N=${1:-10}
THREADS=${2:-0}
BIN=$("$ROOT/scripts/build.sh" | tail -1)
W=${BENCH_DIR:-$ROOT/bench-out/synth}
CAMS=12
now() { date +%s.%N; }
run() { # FRAMES
  rm -rf "$W/studio"
  local t0 t1
  t0=$(now)
  "$BIN/hfc-synth" -o "$W/studio" --preset full --cameras $CAMS --frames "$1" --scan-frames 0 \
    --board-frames 0 --threads "$THREADS" --quiet
  t1=$(now)
  echo "$t0 $t1" | awk '{printf "%.3f", $2 - $1}'
}
mkdir -p "$W"
ta=$(run 2)
tb=$(run $((2 + N)))
echo "synth: full preset, $CAMS cameras 512x512, threads $THREADS ($(nproc) cores)"
echo "  2 frames: $ta s; $((2 + N)) frames: $tb s"
echo "$ta $tb $N $CAMS" | awk '{d = ($2 - $1) / ($3 * $4); printf "  %.3f s per frame per camera (%.2f camera-frames/s; target >= 1)\n", d, 1 / d}'
