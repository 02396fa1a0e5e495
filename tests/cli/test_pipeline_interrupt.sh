#!/usr/bin/env bash
# Interruption: `make -j2 dataset` killed with SIGKILL (the whole process group: make and its
# tools) 10 times at random moments, each followed by a rerun, ends with outputs identical to an
# uninterrupted run's: every tool writes atomically, so no rule ever sees a half file. Stale
# temp files of killed tools (.NAME.tmp-XXXXXX) are the only leftovers, and they are counted.
. "$(dirname "$0")/lib.sh"
[ -n "${HFC_DATA_DIR:-}" ] && [ -f "$HFC_DATA_DIR/makehuman/mesh/base.obj" ] ||
  { echo "SKIP: HFC_DATA_DIR (MakeHuman assets) missing"; exit 77; }
command -v setsid >/dev/null || { echo "SKIP: setsid missing"; exit 77; }
OPTS="--cameras 8 --frames 2 --size 128x128 --scan-frames 1 --board-frames 0"
MK=(make -s -f "$HFC_SOURCE_DIR/Makefile.pipeline" SYNTH_OPTS="$OPTS" THREADS=1
    TEMPLATE_VERTICES=1500 CHAMFER_POINTS=1500 HFC_BUILD_DIR="$(dirname "$HFC_BIN")")

t0=$(date +%s%N)
expect_ok "${MK[@]}" STUDIO="$T/ref" -j2 dataset
ref_ms=$(( ($(date +%s%N) - t0) / 1000000 ))
echo "uninterrupted dataset: $ref_ms ms"

# Rounds on fresh studios until 10 runs have been killed while working: a kill lands at a random
# moment in the first half of an uninterrupted run's time, and the run after a kill resumes the
# same studio until one completes; then its outputs must equal the reference's.
list() { (cd "$1" && find . -type f ! -name '.*.tmp-*' | sort); }
RANDOM=20261213
kills=0 round=0 tmps=0
while [ "$kills" -lt 10 ] && [ "$round" -lt 6 ]; do
  round=$((round + 1))
  I="$T/int$round"
  while :; do
    ms=$(( 100 + RANDOM % (ref_ms / 2 + 1) ))
    setsid "${MK[@]}" STUDIO="$I" -j2 dataset >"$T/int.log" 2>&1 &
    pid=$!
    sleep "$(awk -v m="$ms" 'BEGIN { printf "%.3f", m / 1000 }')"
    if [ "$kills" -lt 10 ] && kill -0 "$pid" 2>/dev/null && kill -9 -- "-$pid" 2>/dev/null; then
      kills=$((kills + 1))
      wait "$pid" 2>/dev/null
      echo "round $round: killed at $ms ms (kill $kills)"
      continue
    fi
    wait "$pid"
    rc=$?
    [ $rc -eq 0 ] || { fail "round $round: the run after the kills failed ($rc): $(tail -3 "$T/int.log")"; break; }
    break
  done
  expect_ok "${MK[@]}" STUDIO="$I" -q dataset
  if [ "$(list "$T/ref")" = "$(list "$I")" ]; then pass; else
    fail "round $round: file sets differ: $(diff <(list "$T/ref") <(list "$I") | head -5 | tr '\n' ' ')"; fi
  same=0 differ=0
  while read -r f; do
    if cmp -s "$T/ref/$f" "$I/$f"; then same=$((same + 1)); else differ=$((differ + 1)); echo "round $round differs: $f"; fi
  done < <(list "$T/ref")
  echo "round $round: identical outputs $same, different $differ"
  assert_near "$differ" 0 0 "(round $round: outputs that differ from the uninterrupted run)"
  tmps=$((tmps + $(find "$I" -name '.*.tmp-*' | wc -l)))
  rm -rf "$I"
done
assert_near "$kills" 10 0 "(runs killed while working)"
echo "stale temp files left by killed tools: $tmps"
finish
