#!/usr/bin/env bash
# hfc-montage: contract, sheet geometry and pixel values, and bad inputs / outputs (one stderr
# line naming the file, no output, an existing output untouched, no temp file left).
. "$(dirname "$0")/lib.sh"
M=$(tool hfc-montage)
command -v oiiotool >/dev/null || { echo "oiiotool not found: skipped"; exit 77; }

check_tool_contract hfc-montage

# to_ppm FILE: converts the sheet once with oiiotool (an independent reader) to FILE.ppm;
# pixel FILE X Y then prints "R G B" of one pixel from it. (Tool start-up dominates run time,
# so each sheet is decoded once.)
to_ppm() { oiiotool "$1" -o "$1.ppm"; }
pixel() {
  local hdr w
  hdr=$(head -n 3 "$1.ppm" | wc -c)
  w=$(head -n 2 "$1.ppm" | tail -n 1 | cut -d' ' -f1)
  od -An -tu1 -v -j $((hdr + 3 * ($3 * w + $2))) -N 3 "$1.ppm" | xargs
}
size_of() { # WxH, from the .ppm when there is one
  if [ -e "$1.ppm" ]; then head -n 2 "$1.ppm" | tail -n 1 | tr ' ' x; return; fi
  oiiotool --info "$1" | sed -n 's/^[^:]*: *\([0-9]*\) x *\([0-9]*\),.*/\1x\2/p'
}

# Inputs of every kind: u8 RGB (white), u16 gray, u8 RGBA (half-transparent black), JPEG,
# and a float "distance transform": a 0..3.87 ramp next to +inf.
oiiotool --pattern constant:color=1,1,1 40x20 3 -d uint8 -o "$T/white.png" \
  --pattern fill:top=0:bottom=1 64x64 1 -d uint16 -o "$T/g16.png" \
  --pattern constant:color=0,0,0,0.5 30x30 4 -d uint8 -o "$T/rgba.png" \
  --pattern checker:width=8:height=8 48x32 3 -d uint8 -o "$T/photo.jpg" \
  --pattern constant:color=1e39 16x8 1 --pattern fill:left=0:right=8 32x8 1 \
  --paste +16+0 -d float -o "$T/dt.exr"

# Default: 5 inputs -> 3 columns x 2 rows of 256x256 tiles with 4-pixel gaps.
expect_ok "$M" -o "$T/sheet.png" "$T/white.png" "$T/g16.png" "$T/rgba.png" "$T/photo.jpg" "$T/dt.exr"
assert_file "$T/sheet.png"
to_ppm "$T/sheet.png"
[ "$(size_of "$T/sheet.png")" = "784x524" ] && pass || fail "sheet size $(size_of "$T/sheet.png"), want 784x524"
# Centre of the white tile is white; the gap is grey 128; half-transparent black over grey is 64.
[ "$(pixel "$T/sheet.png" 132 132)" = "255 255 255" ] && pass || fail "white tile: $(pixel "$T/sheet.png" 132 132)"
[ "$(pixel "$T/sheet.png" 1 1)" = "128 128 128" ] && pass || fail "background: $(pixel "$T/sheet.png" 1 1)"
read -r r _ _ <<<"$(pixel "$T/sheet.png" 652 132)"
assert_near "$r" 64 1 "(alpha 0.5 over grey 128)"

# The float image alone at 1:1: the ramp is divided by its largest finite value, +inf is white.
expect_ok "$M" --tile 32x8 -o "$T/dt.png" "$T/dt.exr"
to_ppm "$T/dt.png"
[ "$(size_of "$T/dt.png")" = "40x16" ] && pass || fail "dt sheet size $(size_of "$T/dt.png")"
[ "$(pixel "$T/dt.png" 4 4)" = "0 0 0" ] && pass || fail "ramp start: $(pixel "$T/dt.png" 4 4)"
[ "$(pixel "$T/dt.png" 19 4)" = "255 255 255" ] && pass || fail "largest finite: $(pixel "$T/dt.png" 19 4)"
[ "$(pixel "$T/dt.png" 30 4)" = "255 255 255" ] && pass || fail "+inf: $(pixel "$T/dt.png" 30 4)"
read -r r _ _ <<<"$(pixel "$T/dt.png" 11 4)"
assert_near "$r" 119 3 "(ramp middle: 7/15 of white)"

# --cols, --tile and --label set the geometry (labels add a 10-pixel strip under each row).
expect_ok "$M" --cols 2 --tile 100x50 --label -o "$T/lab.png" "$T/white.png" "$T/g16.png" "$T/dt.exr"
[ "$(size_of "$T/lab.png")" = "212x132" ] && pass || fail "labelled size $(size_of "$T/lab.png"), want 212x132"
# Deterministic: the same command gives the same bytes, whatever the thread count.
expect_ok "$M" --threads 1 --cols 2 --tile 100x50 --label -o "$T/lab1.png" "$T/white.png" "$T/g16.png" "$T/dt.exr"
cmp -s "$T/lab.png" "$T/lab1.png" && pass || fail "output depends on --threads"

# Usage errors: exit 2.
expect_fail '^hfc-montage: -o SHEET is required' "$M" "$T/white.png"
expect_fail '^hfc-montage: --tile: "10" is not WxH' "$M" --tile 10 -o "$T/x.png" "$T/white.png"
assert_no_file "$T/x.png"

# Corrupt inputs, made from valid files.
sz=$(stat -c %s "$T/white.png"); head -c $((sz / 2)) "$T/white.png" >"$T/trunc.png"
sz=$(stat -c %s "$T/photo.jpg"); head -c $((sz / 2)) "$T/photo.jpg" >"$T/trunc.jpg"
sz=$(stat -c %s "$T/dt.exr"); head -c $((sz - 20)) "$T/dt.exr" >"$T/corrupt.exr"
head -c 2000 /dev/urandom >"$T/garbage.png"
: >"$T/empty.png"

cp "$T/sheet.png" "$T/keep.png"
snapshot "$T/keep.png"
bad_input() { # REGEX FILE: alternate between an existing output and a new one
  local out=$T/keep.png
  if [ "${3:-}" = new ]; then out=$T/new.png; fi
  expect_fail "$1" "$M" -o "$out" "$T/white.png" "$2"
  assert_no_file "$T/new.png"
}
bad_input "^hfc-montage: $T/missing.png: no such file\$" "$T/missing.png"
bad_input "^hfc-montage: $T/trunc.png: truncated or corrupt PNG file \(.+\)\$" "$T/trunc.png" new
bad_input "^hfc-montage: $T/trunc.jpg: truncated or corrupt JPEG file \(.+\)\$" "$T/trunc.jpg"
bad_input "^hfc-montage: $T/corrupt.exr: truncated or corrupt EXR file \(.+\)\$" "$T/corrupt.exr" new
bad_input "^hfc-montage: $T/garbage.png: not a PNG file\$" "$T/garbage.png"
bad_input "^hfc-montage: $T/empty.png: empty file\$" "$T/empty.png" new
assert_unchanged "$T/keep.png"
assert_no_temp "$T"

# Outputs that cannot be written: a folder without write permission, a missing folder.
mkdir -p "$T/ro"
cp "$T/sheet.png" "$T/ro/keep.png"
snapshot "$T/ro/keep.png"
chmod 555 "$T/ro"
expect_fail "^hfc-montage: $T/ro/keep.png: cannot create output: Permission denied\$" \
  run_as_nobody "$M" -o "$T/ro/keep.png" "$T/white.png"
chmod 755 "$T/ro"
assert_unchanged "$T/ro/keep.png"
assert_no_temp "$T/ro"
expect_fail "^hfc-montage: $T/nodir/out.png: cannot create output: No such file or directory\$" \
  "$M" -o "$T/nodir/out.png" "$T/white.png"
assert_no_file "$T/nodir"

finish
