#!/usr/bin/env bash
# Issue 4 criterion 4 and issue 5 criterion 4: hfc-calib colmap triangulate on the synthetic
# 8-camera studio ($HFC_STUDIO8, 512x512) runs COLMAP's point_triangulator with our poses,
# moves no pose (images.txt against the studio's calib/ to 1e-12) and no intrinsics, and its
# 3D points lie on the GT surface (actor samples gt/points, floor y = 0, cyclorama wall).
. "$(dirname "$0")/lib.sh"
if ! command -v colmap >/dev/null 2>&1; then
  echo "SKIP: the colmap binary is not installed"
  exit 77
fi
export LC_ALL=C
S=${HFC_STUDIO8:?}
C=$(tool hfc-calib)
expect_ok "$C" colmap triangulate --studio "$S" --frame 0 -o "$T/tri" --threads 2
cat "$LAST_STDOUT"
assert_grep '^registered 8 of 8 images, 8 cameras' "$LAST_STDOUT"
assert_grep '^poses kept: max \|dq\| 0, max \|dt\| 0$' "$LAST_STDOUT"
npts=$(sed -n 's/.*cameras, \([0-9]*\) points3D.*/\1/p' "$LAST_STDOUT")
err=$(sed -n 's/^mean reprojection error \([0-9.]*\) px.*/\1/p' "$LAST_STDOUT")
if [ -n "$npts" ] && [ "$npts" -ge 10 ]; then pass; else fail "only '$npts' points triangulated"; fi
assert_near "$err" 0 2.0 "mean reprojection error (px)"

# Poses: every image of frame 0 against the studio's calibration, quaternions normalised.
pose_lines() {
  awk '!/^#/ && NF == 10 && $10 ~ /\/000000\.png$/ {
      s = sqrt($2 * $2 + $3 * $3 + $4 * $4 + $5 * $5); if ($2 < 0) s = -s
      printf "%s %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", $10, $2 / s, $3 / s, $4 / s, $5 / s, $6, $7, $8 }' "$1" | sort
}
pose_lines "$S/calib/images.txt" >"$T/p_gt"
pose_lines "$T/tri/images.txt" >"$T/p_out"
if [ "$(wc -l <"$T/p_gt")" -eq 8 ] && [ "$(cut -d' ' -f1 "$T/p_gt")" = "$(cut -d' ' -f1 "$T/p_out")" ]; then pass; else fail "image names differ"; fi
maxd=$(paste -d' ' "$T/p_gt" "$T/p_out" | awk '{ for (i = 2; i <= 8; i++) { d = $i - $(i + 8); if (d < 0) d = -d; if (d > m) m = d } } END { printf "%.3g", m + 0 }')
echo "max pose difference vs calib/images.txt: $maxd"
assert_near "$maxd" 0 1e-12 "pose difference"
# Intrinsics: focal length and principal point of each camera unchanged (PINHOLE fx = fy may be
# written as SIMPLE_PINHOLE).
intr() { awk '!/^#/ && NF >= 7 { if ($2 == "PINHOLE") print $3, $4, $5, $7, $8; else print $3, $4, $5, $6, $7 }' "$1" | sort; }
if [ "$(intr "$S/calib/cameras.txt")" = "$(intr "$T/tri/cameras.txt")" ]; then pass; else fail "intrinsics changed"; fi

# 3D points against the GT surface of frame 0: distance to the nearest of the actor's 27k
# surface samples, the floor and the wall (radius ring + 1.5 m = 4.7 m).
"$(tool hfc-meshconv)" -q --ascii "$S/gt/points/000000.ply" -o "$T/gt.ply"
awk 'FNR == 1 { f++ } f == 1 && /^end_header/ { body = 1; next }
  f == 1 && body { gx[n] = $1; gy[n] = $2; gz[n] = $3; n++; next }
  f == 2 && !/^#/ && NF > 8 { x = $2; y = $3; z = $4; b = 1e9
    for (i = 0; i < n; i++) { d = (gx[i] - x) ^ 2 + (gy[i] - y) ^ 2 + (gz[i] - z) ^ 2; if (d < b) b = d }
    d = sqrt(b); fl = y < 0 ? -y : y; w = sqrt(x * x + z * z) - 4.7; if (w < 0) w = -w
    if (fl < d) d = fl; if (w < d) d = w; print d }' "$T/gt.ply" "$T/tri/points3D.txt" | sort -g >"$T/dist"
med=$(awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }' "$T/dist")
p80=$(awk '{ a[NR] = $1 } END { print a[int(0.8 * NR + 0.999)] }' "$T/dist")
echo "distance to the GT surface: median $med m, 80th percentile $p80 m over $(wc -l <"$T/dist") points"
assert_near "$med" 0 0.02 "median distance to the GT surface (m)"
assert_near "$p80" 0 0.03 "80th-percentile distance to the GT surface (m)"

# --refine-poses lets bundle_adjuster move them: the run says so, and intrinsics still stay.
expect_ok "$C" colmap triangulate --studio "$S" --frame 0 -o "$T/ref" --refine-poses --threads 2
assert_grep '^poses refined: ' "$LAST_STDOUT"
if [ "$(intr "$S/calib/cameras.txt")" = "$(intr "$T/ref/cameras.txt")" ]; then pass; else fail "intrinsics changed with --refine-poses"; fi
assert_no_temp "$T"
finish
