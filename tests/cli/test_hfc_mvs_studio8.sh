#!/usr/bin/env bash
# hfc-mvs on the shared 8-camera 512x512 studio ($HFC_STUDIO8): issue 5 criterion 1 (cpu engine
# accuracy <= 3 mm median point-to-surface distance, completeness >= 0.85 within 10 mm of the
# gt/points samples; the hull engine's figures as a loose sanity check) and criterion 5 (bad
# input: empty masks, a camera whose image size disagrees with the calibration, a frame seen by
# one camera only, missing files, the colmap engine without CUDA). No timing is asserted.
. "$(dirname "$0")/lib.sh"
S=${HFC_STUDIO8:?HFC_STUDIO8 is not set (ctest fixture studio8)}
MVS=$(tool hfc-mvs)
EVAL=$(tool hfc-cloudeval)
check_tool_contract hfc-mvs
check_tool_contract hfc-cloudeval

# value NAME FILE: the number after "NAME " in hfc-cloudeval's output.
value() { awk -v k="$1" '$1 == k { print $2 }' "$2"; }
# le A B / ge A B: numeric comparisons through awk.
le() { if awk -v a="$1" -v b="$2" 'BEGIN { exit !(a <= b) }'; then pass; else fail "$1 > $2 ${3:-}"; fi; }
ge() { if awk -v a="$1" -v b="$2" 'BEGIN { exit !(a >= b) }'; then pass; else fail "$1 < $2 ${3:-}"; fi; }
evaluate() { # CLOUD OUT
  expect_ok "$EVAL" "$1" --mesh "$S/gt/meshes/000000.ply" --points "$S/gt/points/000000.ply"
  cp "$LAST_STDOUT" "$2"
}

# ---- criterion 1 ----
expect_ok "$MVS" --studio "$S" --frame 0 --masks gt/masks -o "$T/cpu.ply" --quiet
assert_file "$T/cpu.ply"
assert_grep '^property float nx$' "$T/cpu.ply"
assert_grep '^property uchar red$' "$T/cpu.ply"
evaluate "$T/cpu.ply" "$T/cpu.txt"
echo "cpu: $(tr '\n' ' ' <"$T/cpu.txt")"
le "$(value accuracy_median_mm "$T/cpu.txt")" 3.0 "cpu accuracy (mm)"
# The criterion: 0.85 (measured 0.852 on frame 0, docs/recon.md).
ge "$(value completeness "$T/cpu.txt")" 0.85 "cpu completeness"
ge "$(value points "$T/cpu.txt")" 50000 "cpu points"

expect_ok "$MVS" --studio "$S" --frame 0 --masks gt/masks --engine hull -o "$T/hull.ply" --threads 1
evaluate "$T/hull.ply" "$T/hull.txt"
echo "hull: $(tr '\n' ' ' <"$T/hull.txt")"
le "$(value accuracy_median_mm "$T/hull.txt")" 10.0 "hull accuracy (mm)"
ge "$(value completeness "$T/hull.txt")" 0.4 "hull completeness"
# the output does not depend on the thread count
expect_ok "$MVS" --studio "$S" --frame 0 --masks gt/masks --engine hull -o "$T/hull2.ply" --threads 2
if cmp -s "$T/hull.ply" "$T/hull2.ply"; then pass; else fail "hull output differs between 1 and 2 threads"; fi

# ---- criterion 5: a copy of frame 0 to break ----
B="$T/studio"
mkdir -p "$B"
cp -r "$S/calib" "$B/calib"
for d in "$S"/images/cam*; do
  c=$(basename "$d")
  mkdir -p "$B/images/$c" "$B/masks/$c" "$B/empty/$c" "$B/one/$c"
  cp "$d/000000.png" "$B/images/$c/"
  cp "$S/gt/masks/$c/000000.png" "$B/masks/$c/"
  oiiotool "$S/gt/masks/$c/000000.png" --mulc 0 -d uint8 -o "$B/empty/$c/000000.png"
  cp "$B/empty/$c/000000.png" "$B/one/$c/"
done
cp "$S/gt/masks/cam03/000000.png" "$B/one/cam03/"

# empty masks: a documented empty-but-valid cloud, exit 0
expect_ok "$MVS" --studio "$B" --frame 0 --masks empty -o "$T/empty.ply" --quiet
assert_file "$T/empty.ply"
assert_grep '^element vertex 0$' "$T/empty.ply"
expect_ok "$MVS" --studio "$B" --frame 0 --masks empty --engine hull -o "$T/empty_hull.ply" --quiet
assert_grep '^element vertex 0$' "$T/empty_hull.ply"

# an existing output must survive every failure below
echo keep >"$T/out.ply"
snapshot "$T/out.ply"

# a frame seen by one camera only: an error naming the camera
expect_fail "^hfc-mvs: .*one/cam03/000000.png: frame 000000 shows the actor in this camera only \(cam03\)" \
  "$MVS" --studio "$B" --frame 0 --masks one -o "$T/out.ply"
expect_fail "camera only" "$MVS" --studio "$B" --frame 0 --masks one --engine hull -o "$T/out.ply"

# missing files: the mask and the image named
expect_fail "^hfc-mvs: .*masks/cam00/000007.png" "$MVS" --studio "$B" --frame 7 -o "$T/out.ply"
mv "$B/images/cam05/000000.png" "$T/cam05.png"
expect_fail "^hfc-mvs: .*images/cam05/000000.png" "$MVS" --studio "$B" --frame 0 -o "$T/out.ply"
mv "$T/cam05.png" "$B/images/cam05/000000.png"
expect_fail "^hfc-mvs: .*nosuch" "$MVS" --studio "$T/nosuch" --frame 0 -o "$T/out.ply"

# an image whose size disagrees with the calibration: the file named, both sizes
oiiotool "$B/images/cam02/000000.png" --resize 256x256 -o "$T/small.png"
cp "$T/small.png" "$B/images/cam02/000000.png"
expect_fail "^hfc-mvs: .*images/cam02/000000.png: 256x256, but calib/ says 512x512" \
  "$MVS" --studio "$B" --frame 0 -o "$T/out.ply"
expect_fail "images/cam02/000000.png: 256x256" \
  "$MVS" --studio "$B" --frame 0 --engine hull -o "$T/out.ply"
cp "$S/images/cam02/000000.png" "$B/images/cam02/000000.png"
cp "$T/small.png" "$B/masks/cam04/000000.png"
expect_fail "^hfc-mvs: .*masks/cam04/000000.png: 256x256" "$MVS" --studio "$B" --frame 0 -o "$T/out.ply"
cp "$S/gt/masks/cam04/000000.png" "$B/masks/cam04/000000.png"

# the colmap engine on a machine whose COLMAP lacks CUDA: a clear error naming the cpu engine
if ! colmap -h 2>/dev/null | grep -qi 'with CUDA'; then
  expect_fail "cpu" "$MVS" --studio "$B" --frame 0 --engine colmap -o "$T/out.ply"
fi

# usage errors exit 2
"$MVS" --studio "$B" --frame 0 --engine foo -o "$T/out.ply" >/dev/null 2>&1
rc=$?
if [ $rc -eq 2 ]; then pass; else fail "bad --engine: exit $rc, want 2"; fi
"$MVS" --frame 0 -o "$T/out.ply" >/dev/null 2>&1
rc=$?
if [ $rc -eq 2 ]; then pass; else fail "missing --studio: exit $rc, want 2"; fi
"$MVS" --studio "$B" --frame 0 --voxel 0 -o "$T/out.ply" >/dev/null 2>&1
rc=$?
if [ $rc -eq 2 ]; then pass; else fail "--voxel 0: exit $rc, want 2"; fi

assert_unchanged "$T/out.ply"
assert_no_temp "$T"
finish
