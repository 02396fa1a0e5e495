#!/usr/bin/env bash
# Benchmark: hfc-key and hfc-dt in many-files mode versus the baseline `oiiotool IN -o OUT`
# transcoding the same PNGs, measured in the same run on the same files.
#   bench/key_dt.sh [N] [SIZE]       defaults: 500 images of 1024x1024
# Environment: HFC_BUILD_DIR (tools; built when missing), BENCH_DIR (work folder, default
# bench-out/key_dt), BENCH_THREADS (threads for both sides, default 1: a per-core comparison).
# Prints the time per image of each side and the ratios; target: ratio <= 1.5.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
N=${1:-500}
SIZE=${2:-1024x1024}
THREADS=${BENCH_THREADS:-1}
BIN=$("$ROOT/scripts/build.sh" | tail -1)
W=${BENCH_DIR:-$ROOT/bench-out/key_dt}
command -v oiiotool >/dev/null || { echo "key_dt: oiiotool is missing (scripts/install-deps.sh)" >&2; exit 1; }

now() { date +%s.%N; }
mkdir -p "$W"
if [ "$(ls "$W/in" 2>/dev/null | grep -c '^frame_.*\.png$')" != "$N" ] || [ ! -f "$W/in/.size-$SIZE" ]; then
  echo "key_dt: rendering $N green-screen images of $SIZE (once; reused by later runs)"
  rm -rf "$W/in"
  "$BIN/hfc-greenscreen" -O "$W/in" --count "$N" --size "$SIZE" --seed 7 --quiet
  touch "$W/in/.size-$SIZE"
fi
rm -rf "$W/oiio" "$W/masks" "$W/dt"
mkdir -p "$W/oiio" "$W/masks" "$W/dt"
mapfile -t IN < <(ls "$W"/in/frame_*.png)
# Warm the page cache so neither side pays for the first read.
cat "${IN[@]}" >/dev/null

t0=$(now)
for f in "${IN[@]}"; do oiiotool --threads "$THREADS" "$f" -o "$W/oiio/$(basename "$f")"; done
t1=$(now)
# A second baseline without per-file start-up: one oiiotool process over the frame sequence.
rm -rf "$W/oiio"
mkdir -p "$W/oiio"
oiiotool --threads "$THREADS" --frames 0-$((N - 1)) "$W/in/frame_%04d.png" -o "$W/oiio/frame_%04d.png"
t1b=$(now)
t1s=$(now)
"$BIN/hfc-key" --quiet --threads "$THREADS" -O "$W/masks" "${IN[@]}"
t2=$(now)
"$BIN/hfc-dt" --quiet --threads "$THREADS" -O "$W/dt" "$W"/masks/*.png
t3=$(now)

awk -v n="$N" -v a="$t0" -v b="$t1" -v bb="$t1b" -v s="$t1s" -v c="$t2" -v d="$t3" -v th="$THREADS" -v size="$SIZE" 'BEGIN {
  base = (b - a) / n * 1000; seq = (bb - b) / n * 1000; key = (c - s) / n * 1000; dt = (d - c) / n * 1000;
  printf "key_dt: %d images of %s, %d thread(s)\n", n, size, th;
  printf "  baseline oiiotool IN -o OUT   %8.2f ms/image  (one process per file)\n", base;
  printf "  oiiotool --frames (1 process) %8.2f ms/image  (no start-up; key/dt ratios to it: %.2f, %.2f)\n", seq, key / seq, dt / seq;
  printf "  hfc-key -O (PNG in, mask out) %8.2f ms/image   ratio %.2f\n", key, key / base;
  printf "  hfc-dt -O (mask in, EXR out)  %8.2f ms/image   ratio %.2f\n", dt, dt / base;
  printf "  key + dt                      %8.2f ms/image   ratio %.2f (target per tool: <= 1.5)\n", key + dt, (key + dt) / base;
}'
