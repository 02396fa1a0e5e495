#!/usr/bin/env bash
# Benchmark: Makefile.pipeline's parallel speed-up on the masks + dt stages of the full
# synthetic preset's cameras (12 cameras, 512x512), make -j2 against the baseline make -j1 in
# the same run on the same studio. Every tool runs with --threads 1, so the parallelism is
# make's own (one image per job).
#   bench/pipeline.sh [FRAMES]          default 10 frames (12 x 10 = 120 images)
# Environment: HFC_BUILD_DIR (tools; built when missing), BENCH_DIR (work folder, default
# bench-out/pipeline). Prints seconds for each and the speed-up; target: >= 1.7 on 2 cores.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
FRAMES=${1:-10}
BIN=$("$ROOT/scripts/build.sh" | tail -1)
W=${BENCH_DIR:-$ROOT/bench-out/pipeline}
S=$W/studio
OPTS="--preset full --frames $FRAMES --scan-frames 0 --board-frames 0"
MK=(make -s -f "$ROOT/Makefile.pipeline" STUDIO="$S" SYNTH_OPTS="$OPTS" THREADS=1
    HFC_BUILD_DIR="$(dirname "$BIN")")
mkdir -p "$W"
echo "pipeline: rendering the studio (once; reused by later runs): hfc-synth $OPTS"
"${MK[@]}" synth
cat "$S"/images/*/*.png >/dev/null
now() { date +%s.%N; }
run() {
  rm -rf "$S/masks" "$S/dt"
  local t0 t1
  t0=$(now)
  "${MK[@]}" "-j$1" masks dt
  t1=$(now)
  awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }'
}
n=$(ls "$S"/images/*/*.png | wc -l)
t1=$(run 1)
t2=$(run 2)
printf 'pipeline: masks + dt of %d images: make -j1 (baseline) %.1f s, make -j2 %.1f s\n' "$n" "$t1" "$t2"
printf 'pipeline: speed-up -j2 / -j1 = %.2f (target >= 1.7 on 2 cores)\n' "$(awk -v a="$t1" -v b="$t2" 'BEGIN { print a / b }')"
