#!/usr/bin/env bash
# hfc-key and hfc-greenscreen: contract, good single and batch runs (output kinds, sizes, mask
# values, determinism), and bad inputs / outputs (one stderr line naming the file, no output,
# an existing output untouched, no temp file left). Keying accuracy is measured in
# tests/unit/test_key.c, not here.
. "$(dirname "$0")/lib.sh"
K=$(tool hfc-key)
G=$(tool hfc-greenscreen)
command -v oiiotool >/dev/null || { echo "oiiotool not found: skipped"; exit 77; }

check_tool_contract hfc-key
check_tool_contract hfc-greenscreen

# infos FILE...: one oiiotool call (tool start-up dominates) for "FILE WxH CHANNELS TYPE" lines
infos() { oiiotool --info "$@" | sed -n 's/^\([^ :]*\) *: *\([0-9]*\) x *\([0-9]*\), *\([0-9]*\) channel, \([a-z0-9]*\).*/\1 \2x\3 \4 \5/p' >"$T/.info"; }
info() { sed -n "s|^$1 ||p" "$T/.info"; }
# distinct byte values of a 1-channel 8-bit image, space separated
values() {
  oiiotool "$1" -o "$1.pgm"
  local hdr
  hdr=$(head -n 3 "$1.pgm" | wc -c)
  tail -c +$((hdr + 1)) "$1.pgm" | od -An -tu1 -v | tr -s ' ' '\n' | sed '/^$/d' | sort -un | xargs
}

# --- the generator: frames, 16-bit alpha, JPEG option, determinism
expect_ok "$G" -O "$T/gen" --count 3 --size 160x120 --seed 5
for i in 0000 0001 0002; do
  assert_file "$T/gen/frame_$i.png"
  assert_file "$T/gen/alpha_$i.png"
done
infos "$T/gen/frame_0001.png" "$T/gen/alpha_0001.png"
[ "$(info "$T/gen/frame_0001.png")" = "160x120 3 uint8" ] && pass || fail "frame: $(info "$T/gen/frame_0001.png")"
[ "$(info "$T/gen/alpha_0001.png")" = "160x120 1 uint16" ] && pass || fail "alpha: $(info "$T/gen/alpha_0001.png")"
expect_ok "$G" -O "$T/gen1" --count 1 --size 160x120 --seed 6 --threads 1
cmp -s "$T/gen/frame_0001.png" "$T/gen1/frame_0000.png" && pass || fail "frame 1 of seed 5 != frame 0 of seed 6"
expect_ok "$G" -O "$T/genj" --count 1 --size 160x120 --seed 5 --jpeg-quality 85 --outfit dark-green --blur 3 --noise 0.01
assert_file "$T/genj/frame_0000.jpg"
assert_no_file "$T/genj/frame_0000.png"
expect_fail '^hfc-greenscreen: --size: "7" is not WxH$' "$G" -O "$T/genx" --size 7
expect_fail '^hfc-greenscreen: -O OUTDIR is required$' "$G" --count 2
assert_no_file "$T/genx"

# --- single mode: mask, 16-bit and float alpha, despilled colour
F=$T/gen/frame_0000.png
expect_ok "$K" "$F" -o "$T/m.png" --alpha "$T/a.png" --despill "$T/d.png"
infos "$T/m.png" "$T/a.png" "$T/d.png"
[ "$(info "$T/m.png")" = "160x120 1 uint8" ] && pass || fail "mask: $(info "$T/m.png")"
[ "$(values "$T/m.png")" = "0 255" ] && pass || fail "mask values: $(values "$T/m.png")"
[ "$(info "$T/a.png")" = "160x120 1 uint16" ] && pass || fail "alpha: $(info "$T/a.png")"
[ "$(info "$T/d.png")" = "160x120 3 uint8" ] && pass || fail "despill: $(info "$T/d.png")"
expect_ok "$K" "$F" -o "$T/m8.png" --alpha "$T/a.exr"
infos "$T/a.exr"
[ "$(info "$T/a.exr")" = "160x120 1 float" ] && pass || fail "exr alpha: $(info "$T/a.exr")"
cmp -s "$T/m.png" "$T/m8.png" && pass || fail "mask depends on the alpha options"
# the same mask from a JPEG input is still a 0/255 mask; --key and options are accepted
expect_ok "$K" "$T/genj/frame_0000.jpg" -o "$T/mj.png" --key 60,170,70 --components 2 --min-area 10 --morph 1 --no-fill-holes
[ "$(values "$T/mj.png")" = "0 255" ] && pass || fail "jpeg mask values: $(values "$T/mj.png")"

# --- batch mode: names from the inputs, identical to single runs, any thread count
mkdir -p "$T/bm" "$T/ba" "$T/bm1"
expect_ok "$K" -O "$T/bm" --alpha-dir "$T/ba" "$T"/gen/frame_000*.png
for i in 0000 0001 0002; do assert_file "$T/bm/frame_$i.png"; assert_file "$T/ba/frame_$i.png"; done
cmp -s "$T/bm/frame_0000.png" "$T/m.png" && pass || fail "batch mask != single mask"
cmp -s "$T/ba/frame_0000.png" "$T/a.png" && pass || fail "batch alpha != single alpha"
expect_ok "$K" --threads 1 -O "$T/bm1" "$T"/gen/frame_000*.png
for i in 0000 0001 0002; do
  cmp -s "$T/bm/frame_$i.png" "$T/bm1/frame_$i.png" && pass || fail "frame $i depends on --threads"
done

# --- usage errors: exit 2, one line
expect_fail '^hfc-key: give -o MASK' "$K" "$F"
expect_fail '^hfc-key: -o takes one input, got 2' "$K" -o "$T/x.png" "$F" "$F"
expect_fail '^hfc-key: --key: "1,2" is not R,G,B$' "$K" -o "$T/x.png" --key 1,2 "$F"
expect_fail '^hfc-key: --alpha-dir and --despill-dir need -O OUTDIR$' "$K" -o "$T/x.png" --alpha-dir "$T" "$F"
expect_fail "^hfc-key: $T/bm and $T/bm are the same folder" "$K" -O "$T/bm" --alpha-dir "$T/bm" "$F"
"$K" -o "$T/x.png" --key 300,2,3 "$F" >/dev/null 2>"$T/.err"
[ $? -eq 2 ] && grep -q '^hfc-key: --key: 300 is not in 0..255$' "$T/.err" && pass || fail "usage error: $(cat "$T/.err")"
assert_no_file "$T/x.png"

# --- bad inputs: run failure (exit 1), one line naming the file, nothing written
sz=$(stat -c %s "$F"); head -c $((sz / 2)) "$F" >"$T/trunc.png"
sz=$(stat -c %s "$T/genj/frame_0000.jpg"); head -c $((sz / 2)) "$T/genj/frame_0000.jpg" >"$T/corrupt.jpg"
head -c 3000 /dev/urandom >"$T/garbage.png"
oiiotool --pattern constant:color=1 64x48 1 -d uint8 -o "$T/gm_small.png" \
  --pattern constant:color=1 160x120 1 -d uint8 -o "$T/gm.png"
cp "$T/m.png" "$T/keep.png"
snapshot "$T/keep.png"
n_bad=0
bad() { # REGEX ARGS...: alternately an existing output (kept) and new ones (not created)
  local re=$1
  shift
  n_bad=$((n_bad + 1))
  if [ $((n_bad % 2)) -eq 1 ]; then
    expect_fail "$re" "$K" -o "$T/keep.png" --alpha "$T/keep_a.png" "$@"
  else
    expect_fail "$re" "$K" -o "$T/new.png" --alpha "$T/new_a.png" --despill "$T/new_d.png" "$@"
  fi
  assert_no_file "$T/new.png"
  assert_no_file "$T/new_a.png"
  assert_no_file "$T/new_d.png"
  assert_no_file "$T/keep_a.png"
}
bad "^hfc-key: $T/missing.png: no such file\$" "$T/missing.png"
bad "^hfc-key: $T/trunc.png: truncated or corrupt PNG file \(.+\)\$" "$T/trunc.png"
bad "^hfc-key: $T/corrupt.jpg: truncated or corrupt JPEG file \(.+\)\$" "$T/corrupt.jpg"
bad "^hfc-key: $T/garbage.png: not a PNG file\$" "$T/garbage.png"
bad "^hfc-key: $T/gm_small.png: size 64x48 does not match $F \(160x120\)\$" --garbage-mask "$T/gm_small.png" "$F"
bad "^hfc-key: $T/nogm.png: no such file\$" --garbage-mask "$T/nogm.png" "$F"
assert_unchanged "$T/keep.png"
assert_no_temp "$T"
expect_ok "$K" -o "$T/mg.png" --garbage-mask "$T/gm.png" "$F"
cmp -s "$T/mg.png" "$T/m.png" && pass || fail "an all-255 garbage mask changed the mask"

# --- outputs that cannot be written: unwritable folder, missing folder (single and batch)
mkdir -p "$T/ro"
cp "$T/m.png" "$T/ro/frame_0000.png"
snapshot "$T/ro/frame_0000.png"
chmod 555 "$T/ro"
expect_fail "^hfc-key: $T/ro/frame_0000.png: cannot create output: Permission denied\$" \
  run_as_nobody "$K" -O "$T/ro" "$F"
chmod 755 "$T/ro"
assert_unchanged "$T/ro/frame_0000.png"
assert_no_temp "$T/ro"
expect_fail "^hfc-key: $T/nodir/m.png: cannot create output: No such file or directory\$" "$K" -o "$T/nodir/m.png" "$F"
expect_fail "^hfc-key: $T/nodir: no such folder\$" "$K" -O "$T/nodir" "$F"
assert_no_file "$T/nodir"

# --- batch with a bad file in the middle: it is named, gets no output, no temp file remains;
# the good files' outputs (if written) are complete masks
mkdir -p "$T/bb"
cp "$T/trunc.png" "$T/frame_bad.png"
expect_fail "^hfc-key: $T/frame_bad.png: truncated or corrupt PNG file \(.+\)\$" \
  "$K" -O "$T/bb" "$T/gen/frame_0000.png" "$T/frame_bad.png" "$T/gen/frame_0001.png"
assert_no_file "$T/bb/frame_bad.png"
assert_no_temp "$T/bb"
for f in "$T"/bb/*.png; do
  [ -e "$f" ] || continue
  cmp -s "$f" "$T/bm/$(basename "$f")" && pass || fail "partial batch output differs: $f"
done
# two inputs with the same basename would overwrite each other
mkdir -p "$T/dup"
cp "$F" "$T/dup/frame_0001.png"
expect_fail "^hfc-key: $T/dup/frame_0001.png: same output name frame_0001.png as $T/gen/frame_0001.png\$" \
  "$K" -O "$T/bb" "$T/gen/frame_0001.png" "$T/dup/frame_0001.png"

finish
