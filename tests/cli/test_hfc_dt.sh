#!/usr/bin/env bash
# CLI tests of hfc-dt: tool contract, exact values of every mode on a box mask, input types,
# batch mode (equal to single runs, independent of --threads), and bad inputs / outputs.
# Every process start costs most of a second here (OpenImageIO's libraries), so runs are
# batched: one oiiotool call makes the inputs, one dumps every output.
. "$(dirname "$0")/lib.sh"
command -v oiiotool >/dev/null || { echo "oiiotool not found: skipped"; exit 77; }
DT=$(tool hfc-dt)

check_tool_contract hfc-dt

# expect_exit RC REGEX CMD...: exit status RC, and stderr one line matching REGEX.
expect_exit() {
  local want=$1
  shift
  expect_fail "$@"
  local rc
  "${@:2}" >/dev/null 2>&1
  rc=$?
  if [ $rc -eq "$want" ]; then pass; else fail "exit $rc, want $want: ${*:2}"; fi
}
# Cheaper variant for the many bad-input runs: runs once, checks the status and the line.
expect_exit1() {
  local want=$1 re=$2
  shift 2
  "$@" >"$LAST_STDOUT" 2>"$LAST_STDERR"
  local rc=$?
  if [ $rc -ne "$want" ]; then fail "exit $rc, want $want: $* :: $(head -c 400 "$LAST_STDERR")"
  elif [ "$(wc -l <"$LAST_STDERR")" -ne 1 ]; then fail "want one stderr line: $(head -c 600 "$LAST_STDERR")"
  elif ! grep -Eq -- "$re" "$LAST_STDERR"; then fail "stderr does not match /$re/: $(cat "$LAST_STDERR")"
  else pass; fi
}

# A 16x12 mask with the box x 4..9, y 3..7 as foreground: 8-bit gray, 16-bit RGB (the first
# channel counts), and an empty and a full mask.
oiiotool --create 16x12 1 --box:color=1:fill=1 4,3,9,7 -d uint8 -o "$T/box.png" \
  --create 16x12 3 --box:color=1,0,0:fill=1 4,3,9,7 -d uint16 -o "$T/box16rgb.png" \
  --create 16x12 1 -d uint8 -o "$T/empty.png" \
  --create 16x12 1 --fill:color=1 0,0,15,11 -d uint8 -o "$T/full.png" >/dev/null
INS=("$T/box.png" "$T/empty.png" "$T/full.png")

# One batch run per mode. The background field (0 outside, >= 1 inside) doubles as a float EXR
# mask of the same box.
for m in b:--to=background bs:--to=background:--signed f:--to=foreground \
  fs:--to=foreground:--signed u: cl:--signed:--max-distance=2.5; do
  name=${m%%:*}
  IFS=: read -r -a args <<<"${m#*:}"
  mkdir -p "$T/$name"
  expect_ok "$DT" "${args[@]}" -O "$T/$name" "${INS[@]}"
done
cp "$T/b/box.exr" "$T/boxf.exr"
mkdir -p "$T/s1" "$T/s3"
expect_ok "$DT" --signed --threads 3 -O "$T/s3" "${INS[@]}" "$T/box16rgb.png" "$T/boxf.exr"
expect_ok "$DT" --signed --threads 1 -O "$T/s1" "${INS[@]}" "$T/box16rgb.png" "$T/boxf.exr"
expect_ok "$DT" "$T/box.png" -o "$T/single.exr" --signed
for n in box empty full box16rgb boxf; do assert_file "$T/s1/$n.exr"; done
assert_no_temp "$T"

oiiotool --info -v "$T/single.exr" >"$T/info.txt"
assert_grep '1 channel, float openexr' "$T/info.txt"
assert_grep 'channel list: Y$' "$T/info.txt"
oiiotool --dumpdata "$T"/*/*.exr "$T/single.exr" >"$T/dump.txt"
# px FILE X Y: pixel (X, Y) of FILE from the dump; 1e30 (failing any assert_near) if absent.
px() {
  awk -v f="$1" -v p="Pixel ($2, $3):" '
    /^[^ ]/ { cur = $1 } cur == f && index($0, p) { sub(/.*: */, ""); print; found = 1; exit }
    END { if (!found) print "1e30" }' "$T/dump.txt"
}
# same_pixels A B: every pixel value of A equals B's.
pixels() { awk -v f="$1" '/^[^ ]/ { cur = $1; next } cur == f' "$T/dump.txt"; }
same_pixels() {
  if [ -n "$(pixels "$1")" ] && [ "$(pixels "$1")" = "$(pixels "$2")" ]; then pass; else fail "pixels differ: $1 $2"; fi
}

# Signed contour (the default mode): contour pixels 0, inside negative, outside positive.
S=$T/s1/box.exr
assert_near "$(px "$S" 0 0)" 5 1e-4 "(0,0) -> contour pixel (4,3)"
assert_near "$(px "$S" 4 3)" 0 0 "contour pixel"
assert_near "$(px "$S" 5 4)" -1 1e-4 "inside, next to the contour"
assert_near "$(px "$S" 6 5)" -2 1e-4 "box centre"
assert_near "$(px "$S" 15 11)" 7.2111026 1e-4 "sqrt(52) to (9,7)"
assert_near "$(px "$S" 12 5)" 3 1e-4 "right of the box"
assert_near "$(px "$T/u/box.exr" 6 5)" 2 1e-4 "unsigned contour"
assert_near "$(px "$T/u/box.exr" 15 11)" 7.2111026 1e-4
assert_near "$(px "$T/f/box.exr" 0 0)" 5 1e-4 "to foreground"
assert_near "$(px "$T/f/box.exr" 6 5)" 0 0
assert_near "$(px "$T/f/box.exr" 12 9)" 3.6055513 1e-4 "sqrt(13) to (9,7)"
assert_near "$(px "$T/b/box.exr" 0 0)" 0 0 "to background"
assert_near "$(px "$T/b/box.exr" 5 4)" 2 1e-4
assert_near "$(px "$T/b/box.exr" 6 5)" 3 1e-4
# Signed foreground and background modes: d(fg) - d(bg), the same field.
assert_near "$(px "$T/fs/box.exr" 6 5)" -3 1e-4
assert_near "$(px "$T/fs/box.exr" 0 0)" 5 1e-4
assert_near "$(px "$T/fs/box.exr" 4 3)" -1 1e-4
same_pixels "$T/fs/box.exr" "$T/bs/box.exr"
# Clamping keeps the sign and clamps infinities.
assert_near "$(px "$T/cl/box.exr" 0 0)" 2.5 1e-6
assert_near "$(px "$T/cl/box.exr" 5 4)" -1 1e-4
assert_near "$(px "$T/cl/empty.exr" 3 3)" 2.5 0
assert_near "$(px "$T/cl/full.exr" 3 3)" -2.5 0
# Empty and full masks: no contour, so +inf / -inf where signed and inside. oiiotool 2.4's
# --dumpdata prints -inf as "inf", so the signs are read through a clamp to [-9, 9].
assert_grep '^inf$' <(px "$T/u/empty.exr" 7 7)
assert_grep '^inf$' <(px "$T/f/empty.exr" 1 1)
assert_near "$(px "$T/f/full.exr" 3 3)" 0 0
assert_near "$(px "$T/b/empty.exr" 3 3)" 0 0
consts=$(oiiotool "$T/u/empty.exr" --clamp:min=-9:max=9 --printstats \
  "$T/u/full.exr" --clamp:min=-9:max=9 --printstats \
  "$T/s1/empty.exr" --clamp:min=-9:max=9 --printstats \
  "$T/s1/full.exr" --clamp:min=-9:max=9 --printstats \
  "$T/bs/full.exr" --clamp:min=-9:max=9 --printstats \
  "$T/fs/empty.exr" --clamp:min=-9:max=9 --printstats | sed -n 's/^ *Constant Color: *//p' | tr '\n' ' ')
if [ "$consts" = "9.000000 (float) 9.000000 (float) 9.000000 (float) -9.000000 (float) -9.000000 (float) 9.000000 (float) " ]; then
  pass
else
  fail "infinities of empty/full masks: $consts"
fi
# Input types, thread counts, batch vs single: identical fields.
same_pixels "$S" "$T/s1/box16rgb.exr"
same_pixels "$S" "$T/s1/boxf.exr"
same_pixels "$S" "$T/single.exr"
for n in box empty full box16rgb boxf; do same_pixels "$T/s1/$n.exr" "$T/s3/$n.exr"; done

# Usage errors: exit 2, one line, nothing written.
expect_exit 2 '^hfc-dt: give exactly one of -o' "$DT" "$T/box.png"
expect_exit1 2 '^hfc-dt: give exactly one of -o' "$DT" "$T/box.png" -o "$T/x.exr" -O "$T/u"
expect_exit1 2 '^hfc-dt: -o takes one input' "$DT" "$T/box.png" "$T/empty.png" -o "$T/x.exr"
expect_exit1 2 "^hfc-dt: .*x.png: the output must be an .exr file" "$DT" "$T/box.png" -o "$T/x.png"
mkdir -p "$T/sub"
cp "$T/box.png" "$T/sub/box.png"
expect_exit1 2 "^hfc-dt: .*sub/box.png: output .*box.exr would also be that of" \
  "$DT" -O "$T/sub" "$T/box.png" "$T/sub/box.png"
expect_exit1 2 "^hfc-dt: .*boxf.exr: the output would overwrite this input" "$DT" "$T/boxf.exr" -o "$T/boxf.exr"
expect_exit1 2 '^hfc-dt: --max-distance' "$DT" "$T/box.png" -o "$T/x.exr" --max-distance -1
assert_no_file "$T/x.exr"
assert_no_file "$T/x.png"
assert_no_file "$T/sub/box.exr"

# Bad inputs: exit 1, one line naming the file, no output, an existing output untouched.
head -c 60 "$T/box.png" >"$T/trunc.png"
echo "this is not an image" >"$T/garbage.png"
head -c 120 "$T/boxf.exr" >"$T/trunc.exr"
printf 'v/1\001\002\000\000garbage garbage garbage' >"$T/magic.exr"
cp "$S" "$T/keep.exr"
for bad in nope.png trunc.png garbage.png trunc.exr magic.exr; do
  snapshot "$T/keep.exr"
  expect_exit1 1 "^hfc-dt: .*$bad: " "$DT" "$T/$bad" -o "$T/keep.exr"
  assert_unchanged "$T/keep.exr"
done
expect_exit1 1 "^hfc-dt: .*trunc.png: " "$DT" "$T/trunc.png" -o "$T/bad-out.exr"
assert_no_file "$T/bad-out.exr"
assert_no_temp "$T"

# Batch with one bad file: one line names it, it gets no output, the files before it are
# written; files after it may or may not have been started (they are complete if present).
mkdir -p "$T/mixed"
expect_exit1 1 "^hfc-dt: .*garbage.png: " "$DT" -O "$T/mixed" "$T/box.png" "$T/garbage.png" "$T/empty.png"
assert_file "$T/mixed/box.exr"
assert_no_file "$T/mixed/garbage.exr"
assert_no_temp "$T/mixed"

# Bad outputs: a missing folder, and a folder we may not write (as nobody, since root may).
expect_exit1 1 "^hfc-dt: .*nodir/out.exr: " "$DT" "$T/box.png" -o "$T/nodir/out.exr"
expect_exit1 1 "^hfc-dt: .*nodir/box.exr: " "$DT" "$T/box.png" -O "$T/nodir"
assert_no_file "$T/nodir"
mkdir -p "$T/ro"
cp "$S" "$T/ro/old.exr"
snapshot "$T/ro/old.exr"
chmod 555 "$T/ro"
expect_exit1 1 "^hfc-dt: .*ro/new.exr: " run_as_nobody "$DT" "$T/box.png" -o "$T/ro/new.exr"
expect_exit1 1 "^hfc-dt: .*ro/old.exr: " run_as_nobody "$DT" "$T/box.png" -o "$T/ro/old.exr"
chmod 755 "$T/ro"
assert_no_file "$T/ro/new.exr"
assert_unchanged "$T/ro/old.exr"
assert_no_temp "$T"

finish
