#!/usr/bin/env bash
# hfc-lightfit: tool contract, an exact fit on a constant-colour studio, hostile inputs.
. "$(dirname "$0")/lib.sh"
export LC_ALL=C
check_tool_contract hfc-lightfit
L=$(tool hfc-lightfit)
if ! command -v oiiotool >/dev/null; then echo "oiiotool missing: skipped"; exit 77; fi

# A two-camera studio: a sphere of radius 0.5 at (0, 0, 3), albedo (200, 200, 200)/255, seen by
# two 64x48 pinhole cameras; the images are flat colours, so the exact fit is shade = colour /
# albedo in c0 and 0 in every other coefficient.
S="$T/studio"
mkdir -p "$S/calib" "$S/gt/meshes" "$S/images/cam00" "$S/images/cam01" "$S/masks/cam00" "$S/masks/cam01"
cat >"$S/calib/cameras.txt" <<'EOF'
# Camera list with one line of data per camera:
#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]
1 PINHOLE 64 48 60 60 32 24
2 PINHOLE 64 48 70 70 32 24
EOF
cat >"$S/calib/images.txt" <<'EOF'
# Image list with two lines of data per image:
#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME
#   POINTS2D[] as (X, Y, POINT3D_ID)
1 1 0 0 0 0 0 0 1 cam00

2 1 0 0 0 0.2 0.1 0 2 cam01

EOF
printf '# 3D point list with one line of data per point:\n' >"$S/calib/points3D.txt"

# UV sphere PLY (ascii), 16 rings x 32 segments.
sphere_ply() { # $1 output, $2 colour line suffix ("200 200 200"), $3 optional bad x value
  awk -v col="$2" -v bad="${3:-}" 'BEGIN {
    nl = 16; nn = 32; pi = 3.14159265358979; nv = 2 + (nl - 1) * nn; nf = 2 * nn * (nl - 1);
    print "ply"; print "format ascii 1.0"; print "element vertex " nv;
    print "property float x"; print "property float y"; print "property float z";
    if (col != "") { print "property uchar red"; print "property uchar green"; print "property uchar blue"; }
    print "element face " nf; print "property list uchar int vertex_indices"; print "end_header";
    for (i = 0; i <= nl; i++) { n = (i == 0 || i == nl) ? 1 : nn; th = pi * i / nl;
      for (j = 0; j < n; j++) { ph = 2 * pi * j / nn;
        x = 0.5 * sin(th) * cos(ph); if (bad != "" && i == 3 && j == 0) x = bad;
        printf "%.9g %.9g %.9g%s\n", x, 0.5 * cos(th), 3 + 0.5 * sin(th) * sin(ph), (col != "" ? " " col : "") } }
    for (j = 0; j < nn; j++) { printf "3 0 %d %d\n", 1 + (j + 1) % nn, 1 + j;
      printf "3 %d %d %d\n", nv - 1, 1 + (nl - 2) * nn + j, 1 + (nl - 2) * nn + (j + 1) % nn }
    for (i = 1; i < nl - 1; i++) for (j = 0; j < nn; j++) {
      a = 1 + (i - 1) * nn + j; b = 1 + (i - 1) * nn + (j + 1) % nn; c = a + nn; d = b + nn;
      printf "3 %d %d %d\n3 %d %d %d\n", a, b, d, a, d, c } }' >"$1"
}
sphere_ply "$S/gt/meshes/000000.ply" "200 200 200"
sphere_ply "$S/gt/meshes/000001.ply" "200 200 200"
px() { awk -v v="$1" 'BEGIN { printf "%.10f", v / 255 }'; }
for f in 000000 000001; do
  oiiotool --pattern constant:color="$(px 128),$(px 64),$(px 32)" 64x48 3 -d uint8 -o "$S/images/cam00/$f.png"
  oiiotool --pattern constant:color="$(px 100),$(px 150),$(px 50)" 64x48 3 -d uint8 -o "$S/images/cam01/$f.png"
  for c in cam00 cam01; do oiiotool --pattern constant:color=1 64x48 1 -d uint8 -o "$S/masks/$c/$f.png"; done
done

expect_ok "$L" --studio "$S" --frames 0-1 --samples 500 --seed 3 -o "$T/light.txt"
assert_grep '^# hifecap SH lighting v1$' "$T/light.txt"
n_rows=$(grep -vc '^#' "$T/light.txt")
assert_near "$n_rows" 2 0 "(rows)"
row1=$(grep '^1 ' "$T/light.txt")
row2=$(grep '^2 ' "$T/light.txt")
n_fields=$(echo "$row1" | wc -w)
assert_near "$n_fields" 28 0 "(fields per row)"
# camera 1: c0 = 128/200, 64/200, 32/200; camera 2: 100/200, 150/200, 50/200; the rest 0.
assert_near "$(echo "$row1" | cut -d' ' -f2)" 0.64 1e-6 "(cam 1 R c0)"
assert_near "$(echo "$row1" | cut -d' ' -f11)" 0.32 1e-6 "(cam 1 G c0)"
assert_near "$(echo "$row1" | cut -d' ' -f20)" 0.16 1e-6 "(cam 1 B c0)"
assert_near "$(echo "$row2" | cut -d' ' -f2)" 0.5 1e-6 "(cam 2 R c0)"
assert_near "$(echo "$row2" | cut -d' ' -f11)" 0.75 1e-6 "(cam 2 G c0)"
maxrest=$(echo "$row1 $row2" | awk '{ m = 0; for (i = 1; i <= NF; i++) { k = (i - 1) % 28; if (k != 0 && k != 1 && k != 10 && k != 19) { v = $i < 0 ? -$i : $i; if (v > m) m = v } } print m }')
assert_near "$maxrest" 0 1e-6 "(other coefficients)"
# deterministic: same output again, and with another thread count
expect_ok "$L" --studio "$S" --frames 0,1 --samples 500 --seed 3 --threads 1 -o "$T/light2.txt"
if cmp -s "$T/light.txt" "$T/light2.txt"; then pass; else fail "output differs across runs"; fi

# ---- hostile input: one line naming the file, no output, old output untouched ----
cp "$T/light.txt" "$T/keep.txt"
snapshot "$T/keep.txt"
expect_fail "^hfc-lightfit: .*000002\.ply: no such file" "$L" --studio "$S" --frames 0-2 -o "$T/keep.txt"
expect_fail "^hfc-lightfit: .*calib.*" "$L" --studio "$T/nowhere" --frames 0 -o "$T/keep.txt"
expect_fail "^hfc-lightfit: --frames '3-1': bad range" "$L" --studio "$S" --frames 3-1 -o "$T/keep.txt"
expect_fail "^hfc-lightfit: --frames 'x': bad frame list" "$L" --studio "$S" --frames x -o "$T/keep.txt"
expect_fail "^hfc-lightfit: .*--meshes" "$L" --studio "$S" --frames 0 --meshes 'gt/m.ply' -o "$T/keep.txt"
expect_fail "^hfc-lightfit: .*required" "$L" --studio "$S" -o "$T/keep.txt"

# wrong image size
S2="$T/s2"; cp -r "$S" "$S2"
oiiotool --pattern constant:color=0.5,0.5,0.5 63x48 3 -d uint8 -o "$S2/images/cam01/000000.png"
expect_fail "^hfc-lightfit: .*cam01/000000\.png: image is 63x48, camera 2 is 64x48" "$L" --studio "$S2" --frames 0 -o "$T/keep.txt"
# mask size differs from the image
cp "$S/images/cam01/000000.png" "$S2/images/cam01/000000.png"
oiiotool --pattern constant:color=1 64x40 1 -d uint8 -o "$S2/masks/cam00/000000.png"
expect_fail "^hfc-lightfit: .*masks/cam00/000000\.png.*64x40" "$L" --studio "$S2" --frames 0 -o "$T/keep.txt"
cp "$S/masks/cam00/000000.png" "$S2/masks/cam00/000000.png"
# missing image and missing mask folder
rm "$S2/images/cam00/000001.png"
expect_fail "^hfc-lightfit: .*cam00/000001\.png: no such file" "$L" --studio "$S2" --frames 0-1 -o "$T/keep.txt"
expect_fail "^hfc-lightfit: .*gt/masks/cam00/000000\.png: no such file" "$L" --studio "$S2" --masks gt/masks --frames 0 -o "$T/keep.txt"
# NaN vertex, mesh without colours, not a mesh
sphere_ply "$S2/gt/meshes/000000.ply" "200 200 200" nan
expect_fail "^hfc-lightfit: .*000000\.ply" "$L" --studio "$S2" --frames 0 -o "$T/keep.txt"
sphere_ply "$S2/gt/meshes/000000.ply" ""
expect_fail "^hfc-lightfit: .*000000\.ply: mesh has no vertex colours" "$L" --studio "$S2" --frames 0 -o "$T/keep.txt"
echo "not a mesh" >"$S2/gt/meshes/000000.ply"
expect_fail "^hfc-lightfit: .*000000\.ply" "$L" --studio "$S2" --frames 0 -o "$T/keep.txt"
cp "$S/gt/meshes/000000.ply" "$S2/gt/meshes/000000.ply"
# a mesh that no camera sees: too few samples
awk '/end_header/ { print; hdr = 1; next } hdr && NF == 6 { $3 = -5 } { print }' "$S/gt/meshes/000000.ply" >"$S2/gt/meshes/000000.ply"
expect_fail "^hfc-lightfit: camera 1 \(cam00\): 0 usable foreground samples" "$L" --studio "$S2" --frames 0 -o "$T/keep.txt"
cp "$S/gt/meshes/000000.ply" "$S2/gt/meshes/000000.ply"
# a distorted camera, two images sharing a camera
sed -i 's/^1 PINHOLE 64 48 60 60 32 24/1 OPENCV 64 48 60 60 32 24 0.1 0 0 0/' "$S2/calib/cameras.txt"
expect_fail "^hfc-lightfit: .*camera 1 \(cam00\): lens distortion is not supported" "$L" --studio "$S2" --frames 0 -o "$T/keep.txt"
cp "$S/calib/cameras.txt" "$S2/calib/cameras.txt"
sed -i 's/^2 1 0 0 0 0.2 0.1 0 2 cam01/2 1 0 0 0 0.2 0.1 0 1 cam01/' "$S2/calib/images.txt"
expect_fail "^hfc-lightfit: .*share camera_id 1" "$L" --studio "$S2" --frames 0 -o "$T/keep.txt"
assert_unchanged "$T/keep.txt"
assert_no_temp "$T"
finish
