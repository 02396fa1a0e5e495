#!/usr/bin/env bash
# Benchmark: hfc_character_eval (the character map Y = C(theta, alpha, t, A, T, d) and its VJP)
# at MakeHuman size (13,380 vertices, 160 joints, 8 influences, 1,500 nodes), DQS and LBS.
#   bench/character_eval.sh [REPS] [THREADS...]    defaults: 200 repetitions; 1 and all cores
# Environment: HFC_BUILD_DIR (libhfc_common.a; built when missing), CC (default cc).
# Prints the minimum and median milliseconds per call of eval, VJP with every gradient, and VJP
# with the pose gradients only.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
REPS=${1:-200}
shift || true
THREADS=("$@")
[ ${#THREADS[@]} -gt 0 ] || THREADS=(1 "$(nproc)")
BIN=$("$ROOT/scripts/build.sh" | tail -1)
BUILD=$(dirname "$BIN")
LIB=$BUILD/libcommon/libhfc_common.a
[ -f "$LIB" ] || { echo "character_eval: $LIB is missing" >&2; exit 1; }
EXE=$BUILD/bench/character_eval
mkdir -p "$(dirname "$EXE")"
${CC:-cc} -std=c11 -O2 -fopenmp -D_GNU_SOURCE -I"$ROOT/libcommon" -I"$ROOT/tests/unit" \
  "$ROOT/bench/character_eval.c" "$LIB" -lm -o "$EXE"
for th in "${THREADS[@]}"; do "$EXE" "$REPS" "$th"; done
