#!/usr/bin/env bash
# hfc-camconv: tool contract, COLMAP <-> EasyMocap round trips, malformed inputs.
. "$(dirname "$0")/lib.sh"
export LC_ALL=C
check_tool_contract hfc-camconv
C=$(tool hfc-camconv)
SRC="$HFC_SOURCE_DIR/tests/cli/data/colmap_model"

# ---- round trips ----
expect_ok "$C" -q -t txt "$SRC" "$T/txt"            # our writer, the reference below
expect_ok "$C" -q -t bin "$T/txt" "$T/bin"          # txt -> bin (folder created)
for f in cameras images points3D; do assert_file "$T/bin/$f.bin"; done
expect_ok "$C" -q -t txt "$T/bin" "$T/txt2"         # bin -> txt: the same bytes
for f in cameras images points3D; do
  if cmp -s "$T/txt/$f.txt" "$T/txt2/$f.txt"; then pass; else fail "$f.txt changed through binary"; fi
done

# COLMAP -> EasyMocap (default direction) -> COLMAP.
expect_ok "$C" -q "$T/bin" "$T/yml"
assert_file "$T/yml/intri.yml"
assert_file "$T/yml/extri.yml"
assert_grep '^   - cam01_frame_000001$' "$T/yml/intri.yml"
assert_grep '^K_cam04_frame_000001: !!opencv-matrix' "$T/yml/intri.yml"
assert_grep '^Rot_cam02_frame_000001: !!opencv-matrix' "$T/yml/extri.yml"
assert_grep '^R_cam02_frame_000001: !!opencv-matrix' "$T/yml/extri.yml"
# OPENCV camera 5 (image 1): cx 342.78315473308373 in COLMAP is 342.28315473308373 in OpenCV.
assert_grep '3\.4228315473308373e\+02' "$T/yml/intri.yml"
expect_ok "$C" -q --image-ext .jpg "$T/yml" "$T/col2"
# Camera 5 (OPENCV) comes back bit-exactly as the camera of cam01_frame_000001.jpg.
want=$(grep '^5 OPENCV' "$T/txt/cameras.txt" | cut -d' ' -f2-)
cid=$(awk '!/^#/ && $NF == "cam01_frame_000001.jpg" { print $9 }' "$T/col2/images.txt")
got=$(awk -v id="$cid" '$1 == id' "$T/col2/cameras.txt" | cut -d' ' -f2-)
if [ -n "$want" ] && [ "$want" = "$got" ]; then pass; else fail "camera changed: <$want> vs <$got>"; fi
# Poses survive through the Rodrigues vector: tvec exactly, the (normalised) quaternion to 1e-15.
unit_q() { awk -v n="$1" '!/^#/ && $NF == n { s = sqrt($2 * $2 + $3 * $3 + $4 * $4 + $5 * $5)
  printf "%.17g %.17g %.17g %.17g %s\n", $2 / s, $3 / s, $4 / s, $5 / s, $6 }' "$2"; }
q1=$(unit_q cam02/frame_000001.jpg "$T/txt/images.txt")
q2=$(unit_q cam02_frame_000001.jpg "$T/col2/images.txt")
for k in 1 2 3 4; do
  assert_near "$(echo "$q1" | cut -d' ' -f$k)" "$(echo "$q2" | cut -d' ' -f$k)" 1e-15 "qvec[$k]"
done
if [ "$(echo "$q1" | cut -d' ' -f5)" = "$(echo "$q2" | cut -d' ' -f5)" ]; then pass; else fail "tx changed"; fi
# The COLMAP model chosen for each EasyMocap camera is the smallest exact one.
assert_grep ' FULL_OPENCV 640 480 ' "$T/col2/cameras.txt"
assert_grep ' SIMPLE_PINHOLE 640 480 531.12345678901238 320.50000000000006 ' "$T/col2/cameras.txt"

# EasyMocap -> EasyMocap rewrites the same values.
expect_ok "$C" -q -f easymocap "$T/yml" "$T/yml2"
if cmp -s "$T/yml/intri.yml" "$T/yml2/intri.yml"; then pass; else fail "intri.yml changed"; fi

# --names and --no-pixel-shift.
expect_ok "$C" -q --names folder "$T/bin" "$T/ymlf"
assert_grep '^   - cam03$' "$T/ymlf/intri.yml"
expect_ok "$C" -q --no-pixel-shift "$T/bin" "$T/ymlns"
assert_grep '3\.4278315473308373e\+02' "$T/ymlns/intri.yml"

# ---- malformed input: one stderr line, exit 1, no output ----
bad() { rm -rf "$T/bad"; cp -r "$T/txt" "$T/bad"; }
bad
sed -i 's/^2 PINHOLE 1920 1080 1401.0000000000002 1399.9999999999998 960.12345678901238 540.98765432109872$/2 PINHOLE 1920 1080 1401 1400 960/' "$T/bad/cameras.txt"
expect_fail '^hfc-camconv: .*/bad/cameras.txt:5: PINHOLE needs 4 parameters, got 3$' "$C" "$T/bad" "$T/out1"
assert_no_file "$T/out1"
bad
sed -i 's/^2 0.97952763689530375 /2 nan /' "$T/bad/images.txt"
expect_fail '/bad/images.txt:[0-9]+: QW: "nan" is not a finite number$' "$C" "$T/bad" "$T/out1"
bad
sed -i 's/^11 0.12345678901234568 /11 0.1234x /' "$T/bad/points3D.txt"
expect_fail '/bad/points3D.txt:4: X: "0.1234x" is not a number$' "$C" "$T/bad" "$T/out1"
bad
rm "$T/bad/images.txt"
expect_fail '/bad: incomplete COLMAP model: no images.txt$' "$C" "$T/bad" "$T/out1"
assert_no_file "$T/out1"
expect_fail ': no such folder$' "$C" "$T/nope" "$T/out1"
mkdir -p "$T/empty"
expect_fail '/empty: neither a COLMAP model' "$C" "$T/empty" "$T/out1"

# Truncated binary files.
for f in cameras images points3D; do
  rm -rf "$T/tb"; cp -r "$T/bin" "$T/tb"
  size=$(stat -c %s "$T/tb/$f.bin")
  head -c $((size - 5)) "$T/bin/$f.bin" >"$T/tb/$f.bin"
  expect_fail "/tb/$f.bin: .*truncated" "$C" "$T/tb" "$T/out1"
done
rm -rf "$T/tb"; cp -r "$T/bin" "$T/tb"
printf 'x' >>"$T/tb/cameras.bin"
expect_fail '/tb/cameras.bin: 1 unexpected bytes after the last camera$' "$C" "$T/tb" "$T/out1"
assert_no_file "$T/out1"

# EasyMocap: R_ and Rot_ that disagree (R_ replaced by the identity), a missing key.
rm -rf "$T/ybad"; cp -r "$T/yml" "$T/ybad"
awk '/^R_cam01_frame_000001:/ { print; print "   rows: 3\n   cols: 1\n   dt: d\n   data: [ 0., 0., 0. ]"; skip = 1; next }
     skip && /^[^ ]/ { skip = 0 } !skip { print }' "$T/yml/extri.yml" >"$T/ybad/extri.yml"
expect_fail 'extri.yml: camera "cam01_frame_000001": R_cam01_frame_000001 \(Rodrigues vector\) and Rot_cam01_frame_000001 \(matrix\) disagree' \
  "$C" "$T/ybad" "$T/out1"
rm -rf "$T/ybad"; cp -r "$T/yml" "$T/ybad"
sed -i 's/^dist_cam03_frame_000001:/distortion_cam03:/' "$T/ybad/intri.yml"
expect_fail 'intri.yml: camera "cam03_frame_000001": no key dist_cam03_frame_000001$' "$C" "$T/ybad" "$T/out1"
rm "$T/ybad/extri.yml"
expect_fail 'ybad/extri.yml: no such file$' "$C" "$T/ybad" "$T/out1"
printf '%%YAML:1.0\nnames: [ a\n' >"$T/ybad/intri.yml"
touch "$T/ybad/extri.yml"
expect_fail "ybad/intri.yml:2: the list opened here is not closed with ']'" "$C" "$T/ybad" "$T/out1"
assert_no_file "$T/out1"

# An existing output survives a failed run, and no temp file is left.
mkdir -p "$T/keep"
expect_ok "$C" -q "$T/bin" "$T/keep"
snapshot "$T/keep/intri.yml"
snapshot "$T/keep/extri.yml"
bad
sed -i 's/^1 SIMPLE_PINHOLE 640 480 /1 SIMPLE_PINHOLE 640 -480 /' "$T/bad/cameras.txt"
expect_fail 'cameras.txt:4: HEIGHT: "-480" is out of range$' "$C" "$T/bad" "$T/keep"
assert_unchanged "$T/keep/intri.yml"
assert_unchanged "$T/keep/extri.yml"
assert_no_temp "$T"
# A conversion that fails after reading (no image size for COLMAP) also writes nothing.
rm -rf "$T/nosize"; cp -r "$T/yml" "$T/nosize"
sed -i '/^[HW]_cam01_frame_000001:/d' "$T/nosize/intri.yml"
expect_fail 'camera "cam01_frame_000001": no image size' "$C" "$T/nosize" "$T/out2"
assert_no_file "$T/out2"
expect_ok "$C" -q --image-size 640x480 "$T/nosize" "$T/out2"
assert_grep '^1 OPENCV 640 480 ' "$T/out2/cameras.txt"

# Usage errors exit 2; an output path that is a file is a run failure.
"$C" -f easymocap -t bin "$T/bin" "$T/out3" 2>/dev/null
rc=$?; if [ $rc -eq 2 ]; then pass; else fail "--output-type with easymocap: exit $rc, want 2"; fi
"$C" --image-size 640 "$T/yml" "$T/out3" 2>/dev/null
rc=$?; if [ $rc -eq 2 ]; then pass; else fail "bad --image-size: exit $rc, want 2"; fi
touch "$T/afile"
expect_fail 'afile: exists and is not a folder$' "$C" "$T/bin" "$T/afile"
assert_no_temp "$T"
finish
