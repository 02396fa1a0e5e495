#!/usr/bin/env bash
# CLI test of hfc-chamfer on the shared 8-camera studio ($HFC_STUDIO8):
#  - issue 5, criterion 2: the exact GT surface samples of frame 0 (inliers) plus 5% uniform
#    outliers and 1% spikes; at least 95% of the outliers and at most 2% of the inliers removed
#    (--points 0, so that kept points keep their exact coordinates and are matched by them);
#  - the oriented normals agree with the GT normals; --points lands within 2% of its target;
#    the output is float32 x y z nx ny nz;
#  - bad input: one stderr line naming the file, exit 1, nothing written.
. "$(dirname "$0")/lib.sh"
C=$(tool hfc-chamfer)
MC=$(tool hfc-meshconv)
check_tool_contract hfc-chamfer

S=${HFC_STUDIO8:-}
if [ -z "$S" ] || [ ! -d "$S/gt/points" ]; then
  echo "no studio8 (HFC_STUDIO8): skipped"
  exit 77
fi
GT="$S/gt/points/000000.ply"

# ---- criterion 2: outlier injection ----
expect_ok "$MC" --ascii "$GT" -o "$T/gt.ply"
# Labels go to labels.txt keyed by the exact coordinate text: "x y z label nx ny nz".
# Outliers and spikes are snapped to a 2^-16 m grid, so their float32 value prints back as the
# same text (%.9g round-trips float32); inliers keep the GT file's own text.
# Random numbers: MINSTD (exact in awk's doubles), seed 12345.
awk -v out="$T/noisy.ply" -v lab="$T/labels.txt" '
  function rnd() { st = (st * 48271) % 2147483647; return st / 2147483647 }
  function snap(v) { return int(v * 65536 + (v < 0 ? -0.5 : 0.5)) / 65536 }
  BEGIN { st = 12345; inhdr = 1 }
  inhdr { if ($1 == "element" && $2 == "vertex") nv = $3
          if ($1 == "end_header") { inhdr = 0; k = 0 }
          next }
  k < nv { k++
           x[k] = $1; y[k] = $2; z[k] = $3; nx[k] = $4; ny[k] = $5; nz[k] = $6
           for (c = 1; c <= 3; c++) { if (k == 1 || $c < lo[c]) lo[c] = $c; if (k == 1 || $c > hi[c]) hi[c] = $c }
         }
  END {
    n_out = int(0.05 * nv + 0.5); n_spk = int(0.01 * nv + 0.5)
    # the spikes: n_spk distinct GT points moved 2-10 cm along +-normal (no longer inliers)
    while (ns < n_spk) { i = 1 + int(rnd() * nv); if (!(i in spk)) { spk[i] = 1; ns++ } }
    total = nv + n_out
    print "ply\nformat ascii 1.0\nelement vertex " total "\nproperty float x\nproperty float y\nproperty float z\nend_header" > out
    for (i = 1; i <= nv; i++) {
      if (i in spk) {
        d = (0.02 + 0.08 * rnd()) * (rnd() < 0.5 ? -1 : 1)
        p = sprintf("%.9g %.9g %.9g", snap(x[i] + d * nx[i]), snap(y[i] + d * ny[i]), snap(z[i] + d * nz[i]))
        print p > out; print p " spike 0 0 0" > lab
      } else {
        p = x[i] " " y[i] " " z[i]
        print p > out; print p " inlier " nx[i] " " ny[i] " " nz[i] > lab
      }
    }
    # uniform outliers in the box of the GT points grown by 0.5 m (the floor at y = 0)
    for (c = 1; c <= 3; c++) { lo[c] -= 0.5; hi[c] += 0.5 }
    if (lo[2] < 0) lo[2] = 0
    for (i = 1; i <= n_out; i++) {
      for (c = 1; c <= 3; c++) q[c] = snap(lo[c] + (hi[c] - lo[c]) * rnd())
      p = sprintf("%.9g %.9g %.9g", q[1], q[2], q[3])
      print p > out; print p " outlier 0 0 0" > lab
    }
    printf "injected: %d inliers, %d spikes, %d uniform outliers\n", nv - n_spk, n_spk, n_out
  }' "$T/gt.ply"
expect_ok "$C" "$T/noisy.ply" --studio "$S" --frame 0 --masks gt/masks --points 0 -o "$T/clean.ply"
cat "$LAST_STDERR"
assert_file "$T/clean.ply"
expect_ok "$MC" --ascii "$T/clean.ply" -o "$T/clean-ascii.ply"
read -r in_frac out_frac spk_frac normal_ok unmatched < <(awk '
  FNR == NR { lab[$1 " " $2 " " $3] = $4; n[$4]++; gx[$1 " " $2 " " $3] = $5; gy[$1 " " $2 " " $3] = $6; gz[$1 " " $2 " " $3] = $7; next }
  /^end_header/ { body = 1; next }
  body && NF >= 6 { key = $1 " " $2 " " $3
         if (!(key in lab)) { unmatched++; next }
         l = lab[key]; kept[l]++
         if (l == "inlier") { dot = $4 * gx[key] + $5 * gy[key] + $6 * gz[key]; if (dot > 0) good++ }
       }
  END { ol = n["outlier"] + n["spike"]
        printf "%.5f %.5f %.5f %.5f %d\n", 1 - kept["inlier"] / n["inlier"],
          1 - (kept["outlier"] + kept["spike"]) / ol, 1 - kept["spike"] / n["spike"],
          good / kept["inlier"], unmatched + 0 }' "$T/labels.txt" "$T/clean-ascii.ply")
echo "criterion 2: inliers removed $in_frac (<= 0.02), outliers removed $out_frac (>= 0.95; spikes alone $spk_frac), inlier normals agreeing with GT $normal_ok, unmatched output points $unmatched"
assert_near "$in_frac" 0.01 0.01 "(fraction of inliers removed, want <= 0.02)"
assert_near "$out_frac" 0.975 0.025 "(fraction of outliers removed, want >= 0.95)"
# gt/points normals are not a clean reference everywhere (eye and mouth interiors; patches of
# the shins whose GT winding points inwards): docs/recon.md
assert_near "$normal_ok" 0.94 0.06 "(inlier normals within 90 degrees of GT, want >= 0.88)"
assert_near "$unmatched" 0 0 "(output points not in the input)"

# ---- downsampling to a target count; the compact layout ----
expect_ok "$C" "$T/noisy.ply" --studio "$S" --frame 0 --masks gt/masks --points 8000 -o "$T/ds.ply"
nv=$(head -c 400 "$T/ds.ply" | grep -a '^element vertex' | awk '{print $3}')
echo "--points 8000: $nv points"
assert_near "$nv" 8000 160 "(downsampled count within 2%)"
hdr=$(grep -abo 'end_header' "$T/ds.ply" | head -1 | cut -d: -f1)
size=$(stat -c %s "$T/ds.ply")
assert_near "$size" $((hdr + 11 + 24 * nv)) 0 "(24 bytes a point after the header)"
head -c "$hdr" "$T/ds.ply" | tr -d '\r' >"$T/hdr.txt"
assert_grep '^format binary_little_endian 1.0' "$T/hdr.txt"
assert_grep '^property float nz' "$T/hdr.txt"
if grep -q 'element face' "$T/hdr.txt"; then fail "faces in a point cloud"; else pass; fi
# the same run twice is byte-identical (deterministic), also with another thread count
expect_ok "$C" "$T/noisy.ply" --studio "$S" --frame 0 --masks gt/masks --points 8000 --threads 1 -o "$T/ds1.ply"
if cmp -s "$T/ds.ply" "$T/ds1.ply"; then pass; else fail "output depends on --threads"; fi

# ---- bad input: one line naming the file, exit 1, no output, an old output untouched ----
O="$T/bad-out.ply"
expect_fail "^hfc-chamfer: $T/missing.ply: " "$C" "$T/missing.ply" --studio "$S" --frame 0 --masks gt/masks -o "$O"
assert_no_file "$O"
head -c 2000 "$GT" >"$T/trunc.ply"
expect_fail "^hfc-chamfer: $T/trunc.ply: .*truncated" "$C" "$T/trunc.ply" --studio "$S" --frame 0 --masks gt/masks -o "$O"
assert_no_file "$O"
{ printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n'
  printf '0 1 0\n0.1 nan 0\n0 1.1 0\n'; } >"$T/nan.ply"
expect_fail "^hfc-chamfer: $T/nan.ply(:[0-9]+)?: vertex 1 has a non-finite coordinate" "$C" "$T/nan.ply" --studio "$S" --frame 0 --masks gt/masks -o "$O"
assert_no_file "$O"
{ printf 'ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n'
  printf '0 1 0\n0.1 inf 0\n'; } >"$T/inf.ply"
expect_fail "^hfc-chamfer: $T/inf.ply(:[0-9]+)?: vertex 1 has a non-finite coordinate" "$C" "$T/inf.ply" --studio "$S" --frame 0 --masks gt/masks -o "$O"
# wrong frame: its masks do not exist
expect_fail "^hfc-chamfer: .*gt/masks/cam00/000007\.png" "$C" "$T/noisy.ply" --studio "$S" --frame 7 --masks gt/masks -o "$O"
assert_no_file "$O"
# empty masks: a studio with the same calibration and all-black masks
mkdir -p "$T/empty"
ln -s "$S/calib" "$T/empty/calib"
for d in "$S"/gt/masks/cam*; do
  c=$(basename "$d")
  mkdir -p "$T/empty/masks/$c"
  oiiotool "$d/000000.png" --mulc 0 -d uint8 -o "$T/empty/masks/$c/000000.png" 2>/dev/null
done
expect_fail "^hfc-chamfer: $T/empty/masks: every mask of frame 0 is empty" "$C" "$T/noisy.ply" --studio "$T/empty" --frame 0 -o "$O"
assert_no_file "$O"
# a cloud wholly outside the hull
{ printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n'
  printf '5 1 5\n5 1.1 5\n5 1.2 5\n'; } >"$T/far.ply"
expect_fail "^hfc-chamfer: $T/far.ply: no point lies inside the visual hull of frame 0" "$C" "$T/far.ply" --studio "$S" --frame 0 --masks gt/masks -o "$O"
assert_no_file "$O"
# a failed run leaves an existing output untouched
cp "$T/ds.ply" "$O"
snapshot "$O"
expect_fail "^hfc-chamfer: $T/nan.ply(:[0-9]+)?: " "$C" "$T/nan.ply" --studio "$S" --frame 0 --masks gt/masks -o "$O"
assert_unchanged "$O"
assert_no_temp "$T"
# usage errors exit 2
"$C" "$T/noisy.ply" --frame 0 -o "$O" >/dev/null 2>&1
rc=$?
assert_near "$rc" 2 0 "(missing --studio: exit 2)"
finish
