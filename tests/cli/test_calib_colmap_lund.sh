#!/usr/bin/env bash
# Issue 4, criterion 3: hfc-calib colmap sfm on the 29 real OpenSfM "lund" photos registers at
# least 25 with a mean reprojection error below 1.5 px, and COLMAP's model_analyzer loads the
# result. Kept cheap (about 90 s of CPU): SIFT on 640-px images, at most 2000 features each,
# the sequential matcher (the photos are a walk around a building) and mapper thresholds
# lowered to what 2000 features give (initial pair 50 inliers, registration 15).
. "$(dirname "$0")/lib.sh"
if ! command -v colmap >/dev/null 2>&1; then
  echo "SKIP: the colmap binary is not installed"
  exit 77
fi
if [ -z "${HFC_DATA_DIR:-}" ] || [ ! -d "$HFC_DATA_DIR/opensfm_lund/images" ]; then
  echo "SKIP: HFC_DATA_DIR/opensfm_lund is missing"
  exit 77
fi
export LC_ALL=C
C=$(tool hfc-calib)
# 8 mapper seeds per database, not the default 4, and up to 2 rounds of matching (the default):
# COLMAP's matching is clock-seeded, and one database let only 1 seed in 12 reach 25 of 29
# (docs/calib.md); a fresh-clone CI check on 2026-12-13 got 15 of 29 with 4 seeds and 1 round.
expect_ok "$C" colmap sfm --images "$HFC_DATA_DIR/opensfm_lund/images" -o "$T/sparse" \
  --matcher sequential --max-image-size 640 --max-features 2000 \
  --init-min-inliers 50 --reg-min-inliers 15 --mapper-attempts 8 --match-attempts 2 --threads 2
cat "$LAST_STDOUT"
for f in cameras images points3D; do assert_file "$T/sparse/$f.txt"; done
reg=$(sed -n 's/^registered \([0-9]*\) of 29 images.*/\1/p' "$LAST_STDOUT")
err=$(sed -n 's/^mean reprojection error \([0-9.]*\) px.*/\1/p' "$LAST_STDOUT")
if [ -n "$reg" ] && [ "$reg" -ge 25 ]; then pass; else fail "registered '$reg' of 29, want >= 25"; fi
assert_near "$err" 0 1.5 "mean reprojection error (px)"
# A flat folder of photos from one phone: one shared camera.
assert_grep '^# Number of cameras: 1$' "$T/sparse/cameras.txt"
assert_grep ' SIMPLE_RADIAL 1024 768 ' "$T/sparse/cameras.txt"
# COLMAP itself loads the text model and agrees on the registered count.
colmap model_analyzer --path "$T/sparse" >"$T/analyzer.txt" 2>&1
rc=$?
if [ $rc -eq 0 ]; then pass; else fail "model_analyzer exit $rc: $(tail -3 "$T/analyzer.txt")"; fi
areg=$(sed -n 's/.*Registered images: \([0-9]*\).*/\1/p' "$T/analyzer.txt")
if [ "$areg" = "$reg" ]; then pass; else fail "model_analyzer registered '$areg', we said '$reg'"; fi
aerr=$(sed -n 's/.*Mean reprojection error: \([0-9.]*\)px.*/\1/p' "$T/analyzer.txt")
assert_near "$aerr" 0 1.5 "model_analyzer's mean reprojection error"
finish
