#!/usr/bin/env bash
# Benchmark: hfc-mvs on the full synthetic preset (8 cameras, 512x512; issue 5 criterion 1).
# Per frame and engine: accuracy (median distance of the cloud points to the GT mesh
# triangles, mm), completeness (fraction of the gt/points samples, the GT surface seen by >= 2
# cameras, with a cloud point within 10 mm) and seconds per frame; the hull engine is the
# baseline and the cpu engine's figures are also given as ratios to it.
#   bench/mvs.sh [FRAMES] [THREADS]     defaults: 2 frames (0 and 1), threads 2
# Environment: HFC_BUILD_DIR (tools; built when missing), BENCH_DIR (work folder, default
# bench-out/mvs), STUDIO (an existing studio with gt/; default: rendered into BENCH_DIR).
# Targets: cpu accuracy <= 3 mm, completeness >= 0.85, <= 20 s per frame on 2 cores.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
FRAMES=${1:-2}
THREADS=${2:-2}
BIN=$("$ROOT/scripts/build.sh" | tail -1)
W=${BENCH_DIR:-$ROOT/bench-out/mvs}
mkdir -p "$W"
S=${STUDIO:-$W/studio8}
if [ ! -f "$S/calib/cameras.txt" ]; then
  "$BIN/hfc-synth" --preset full --cameras 8 --frames "$FRAMES" --scan-frames 0 --board-frames 0 \
    --quiet -o "$S"
fi
now() { date +%s.%N; }
echo "mvs: $S, 8 cameras 512x512, $FRAMES frames, threads $THREADS ($(nproc) cores)"
printf '  %-6s %5s %9s %12s %13s %8s\n' engine frame points accuracy_mm completeness seconds
for engine in hull cpu; do
  : >"$W/$engine.tsv"
  for ((f = 0; f < FRAMES; f++)); do
    out="$W/${engine}_$(printf %06d "$f").ply"
    t0=$(now)
    "$BIN/hfc-mvs" --studio "$S" --frame "$f" --masks gt/masks --engine "$engine" \
      --threads "$THREADS" --quiet -o "$out"
    t1=$(now)
    ev=$("$BIN/hfc-cloudeval" "$out" --mesh "$S/gt/meshes/$(printf %06d "$f").ply" \
      --points "$S/gt/points/$(printf %06d "$f").ply")
    pts=$(awk '$1 == "points" { print $2 }' <<<"$ev")
    acc=$(awk '$1 == "accuracy_median_mm" { print $2 }' <<<"$ev")
    comp=$(awk '$1 == "completeness" { print $2 }' <<<"$ev")
    sec=$(echo "$t0 $t1" | awk '{ printf "%.2f", $2 - $1 }')
    printf '  %-6s %5d %9d %12.3f %13.4f %8.2f\n' "$engine" "$f" "$pts" "$acc" "$comp" "$sec"
    echo "$acc $comp $sec" >>"$W/$engine.tsv"
  done
done
mean() { awk -v c="$1" '{ s += $c } END { printf "%.4f", s / NR }' "$2"; }
ha=$(mean 1 "$W/hull.tsv"); hc=$(mean 2 "$W/hull.tsv"); ht=$(mean 3 "$W/hull.tsv")
ca=$(mean 1 "$W/cpu.tsv"); cc=$(mean 2 "$W/cpu.tsv"); ct=$(mean 3 "$W/cpu.tsv")
echo "  mean   hull: accuracy $ha mm, completeness $hc, $ht s per frame"
echo "  mean   cpu:  accuracy $ca mm, completeness $cc, $ct s per frame"
echo "$ca $ha $cc $hc $ct $ht" | awk '{ printf "  cpu / hull: accuracy x%.3f, completeness x%.3f, time x%.2f\n", $1 / $2, $3 / $4, $5 / $6 }'
echo "$ca $cc $ct" | awk '{ printf "  targets: accuracy <= 3 mm %s, completeness >= 0.85 %s, <= 20 s per frame %s\n", ($1 <= 3 ? "ok" : "MISSED"), ($2 >= 0.85 ? "ok" : "MISSED"), ($3 <= 20 ? "ok" : "MISSED") }'
