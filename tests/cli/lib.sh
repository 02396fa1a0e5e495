# Shared helpers for the CLI tests (bash). Source it first:  . "$(dirname "$0")/lib.sh"
# Environment (set by ctest): HFC_BIN (tools), HFC_SOURCE_DIR, HFC_DATA_DIR, HFC_TEST_TMP.
# Every check counts; `finish` prints "N passed, N failed" and sets the exit status.
set -u
: "${HFC_SOURCE_DIR:=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
: "${HFC_BIN:=${HFC_BUILD_DIR:-$HFC_SOURCE_DIR/build}/bin}"
: "${HFC_TEST_TMP:=/tmp}"
mkdir -p "$HFC_TEST_TMP"
T=$(mktemp -d "$HFC_TEST_TMP/cli-$(basename "$0" .sh)-XXXXXX")
chmod 755 "$T"   # run_as_nobody needs to read inputs here
trap 'rm -rf "$T"' EXIT
PASS=0
FAIL=0
LAST_STDERR="$T/.stderr"
LAST_STDOUT="$T/.stdout"

pass() { PASS=$((PASS + 1)); }
fail() { FAIL=$((FAIL + 1)); echo "FAIL: $*" >&2; }

# tool NAME: absolute path of a built tool.
tool() { echo "$HFC_BIN/$1"; }

# expect_ok CMD...: exit 0.
expect_ok() {
  "$@" >"$LAST_STDOUT" 2>"$LAST_STDERR"
  local rc=$?
  if [ $rc -eq 0 ]; then pass; else fail "expected success (rc $rc): $* :: $(head -c 400 "$LAST_STDERR")"; fi
  return $rc
}

# expect_fail REGEX CMD...: non-zero exit (no crash: rc < 128), stderr is exactly one line,
# and that line matches the extended regex.
expect_fail() {
  local re=$1
  shift
  "$@" >"$LAST_STDOUT" 2>"$LAST_STDERR"
  local rc=$?
  local lines
  lines=$(wc -l <"$LAST_STDERR")
  if [ $rc -eq 0 ]; then
    fail "expected failure, got rc 0: $*"
  elif [ $rc -ge 128 ]; then
    fail "crashed (rc $rc): $* :: $(head -c 400 "$LAST_STDERR")"
  elif [ "$lines" -ne 1 ]; then
    fail "expected one stderr line, got $lines: $* :: $(head -c 600 "$LAST_STDERR")"
  elif ! grep -Eq -- "$re" "$LAST_STDERR"; then
    fail "stderr does not match /$re/: $(cat "$LAST_STDERR")"
  else
    pass
  fi
}

# run_as_nobody CMD...: drops root, so that permission tests mean something under CI's root.
run_as_nobody() {
  if [ "$(id -u)" -eq 0 ]; then
    setpriv --reuid=65534 --regid=65534 --clear-groups -- "$@"
  else
    "$@"
  fi
}

assert_file() { if [ -s "$1" ]; then pass; else fail "missing or empty output: $1"; fi; }
assert_no_file() { if [ -e "$1" ]; then fail "file should not exist: $1"; else pass; fi; }
# snapshot FILE / assert_unchanged FILE: an existing output must survive a failed run.
snapshot() { sha256sum "$1" >"$1.sha256.$$"; }
assert_unchanged() {
  if sha256sum -c --status "$1.sha256.$$"; then pass; else fail "file changed: $1"; fi
  rm -f "$1.sha256.$$"
}
# assert_no_temp DIR: no atomic-write temp file was left behind.
assert_no_temp() {
  local left
  left=$(find "$1" -name '.*.tmp-*' 2>/dev/null | head -3)
  if [ -z "$left" ]; then pass; else fail "temp files left: $left"; fi
}
# assert_near A B TOL: |A - B| <= TOL (floating point, via awk).
assert_near() {
  if awk -v a="$1" -v b="$2" -v t="$3" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= t) }'; then
    pass
  else
    fail "|$1 - $2| > $3 ${4:-}"
  fi
}
assert_grep() { if grep -Eq -- "$1" "$2"; then pass; else fail "/$1/ not in $2"; fi; }

# Each tool honours the shared contract: --help with an example, --version, bad option -> 2.
check_tool_contract() {
  local t
  t=$(tool "$1")
  expect_ok "$t" --help
  assert_grep '^Example:' "$LAST_STDOUT"
  assert_grep '^Usage:' "$LAST_STDOUT"
  expect_ok "$t" --version
  expect_fail "^$1: unknown option --no-such-option" "$t" --no-such-option
  "$t" --no-such-option >/dev/null 2>&1
  local rc=$?
  if [ $rc -eq 2 ]; then pass; else fail "$1: usage error exit $rc, want 2"; fi
}

finish() {
  echo "$PASS passed, $FAIL failed"
  [ "$FAIL" -eq 0 ]
  exit $?
}
