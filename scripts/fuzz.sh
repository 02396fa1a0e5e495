#!/usr/bin/env bash
# Builds the libFuzzer targets and runs each for a while on a copy of its seed corpus.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]     e.g.  scripts/fuzz.sh 60 fuzz_openpose
#
# SECONDS per target (default 15). TARGETs default to every tests/fuzz/fuzz_*.c; the corpus of
# fuzz_<name> is tests/fuzz/corpus/<name>/ (copied, so the checked-in seeds never change).
# Environment: HFC_FUZZ_BUILD_DIR (default build-fuzz, relative to the repository root),
# HFC_FUZZ_JOBS (build parallelism, default 2), HFC_FUZZ_SEED (libFuzzer's -seed; default 0 = a
# random seed each run; CI fixes it so that a run is repeatable up to how far it gets in time).
# Prints one line per target and "N passed, M failed"; exits 1 if any target found a crash,
# a leak, a sanitizer report or a timeout (the reproducer is kept under
# $HFC_FUZZ_BUILD_DIR/fuzz-artifacts/<target>/), 2 on a usage error.
set -u
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
secs=${1:-15}
[ $# -gt 0 ] && shift
if ! [[ $secs =~ ^[0-9]+$ ]] || [ "$secs" -lt 1 ]; then
  echo "fuzz.sh: SECONDS must be a positive integer, got \"$secs\" (usage: scripts/fuzz.sh [SECONDS] [TARGET...])" >&2
  exit 2
fi
build=${HFC_FUZZ_BUILD_DIR:-build-fuzz}
case $build in /*) ;; *) build="$root/$build" ;; esac

targets=()
if [ $# -gt 0 ]; then
  for t in "$@"; do
    t=${t%.c}
    [[ $t == fuzz_* ]] || t="fuzz_$t"
    if [ ! -f "$root/tests/fuzz/$t.c" ]; then
      echo "fuzz.sh: no fuzz target $t (tests/fuzz/$t.c does not exist)" >&2
      exit 2
    fi
    targets+=("$t")
  done
else
  for src in "$root"/tests/fuzz/fuzz_*.c; do
    [ -e "$src" ] && targets+=("$(basename "$src" .c)")
  done
fi
if [ ${#targets[@]} -eq 0 ]; then
  echo "fuzz.sh: no tests/fuzz/fuzz_*.c targets"
  echo "0 passed, 0 failed"
  exit 0
fi

# Configure once with clang (the compiler is fixed in the cache), then rebuild on every run so
# that new sources and seeds are picked up.
if [ ! -f "$build/CMakeCache.txt" ]; then
  mkdir -p "$build"
  CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DHFC_ENABLE_FUZZ=ON >"$build/fuzz-configure.log" 2>&1 || {
    tail -40 "$build/fuzz-configure.log" >&2
    echo "fuzz.sh: configuring $build failed (log: $build/fuzz-configure.log)" >&2
    exit 1
  }
else
  cmake -S "$root" -B "$build" -DHFC_ENABLE_FUZZ=ON >/dev/null || { echo "fuzz.sh: configuring $build failed" >&2; exit 1; }
fi
cmake --build "$build" --target fuzzers -j "${HFC_FUZZ_JOBS:-2}" >"$build/fuzz-build.log" 2>&1 || {
  tail -40 "$build/fuzz-build.log" >&2
  echo "fuzz.sh: building the fuzz targets failed (log: $build/fuzz-build.log)" >&2
  exit 1
}

work=$(mktemp -d "${TMPDIR:-/tmp}/hfc-fuzz-XXXXXX")
trap 'rm -rf "$work"' EXIT
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
passed=0
failed=0
for t in "${targets[@]}"; do
  exe="$build/fuzz/$t"
  seeds="$root/tests/fuzz/corpus/${t#fuzz_}"
  corpus="$work/$t"
  artifacts="$build/fuzz-artifacts/$t"
  log="$build/fuzz-artifacts/$t.log"
  mkdir -p "$corpus" "$artifacts"
  n_seeds=0
  if [ -d "$seeds" ]; then
    cp -R "$seeds/." "$corpus/"
    n_seeds=$(find "$corpus" -type f | wc -l)
  fi
  if [ ! -x "$exe" ]; then
    echo "$t: FAILED (not built: $exe)"
    failed=$((failed + 1))
    continue
  fi
  touch "$work/$t.start"
  # -timeout: one input running 10 s is a bug too; the outer timeout only guards a wedged run.
  timeout -k 10 $((secs + 120)) "$exe" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -seed="${HFC_FUZZ_SEED:-0}" \
    -print_final_stats=1 -artifact_prefix="$artifacts/" "$corpus" >"$log" 2>&1
  rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  n_corpus=$(find "$corpus" -type f | wc -l)
  if [ $rc -eq 0 ]; then
    echo "$t: ok, ${runs:-?} runs in $secs s, corpus $n_seeds -> $n_corpus inputs"
    passed=$((passed + 1))
  else
    art=$(find "$artifacts" -type f -newer "$work/$t.start" 2>/dev/null | head -1)
    what=$(grep -m1 -E '^==[0-9]+==ERROR|^SUMMARY|runtime error|ALARM|out-of-memory|deadly signal' "$log" | cut -c1-160)
    echo "$t: FAILED (exit $rc) ${what:-see log}; log $log${art:+; reproduce: $exe $art}"
    failed=$((failed + 1))
  fi
done
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
