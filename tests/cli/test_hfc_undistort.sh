#!/usr/bin/env bash
# hfc-undistort: images and OpenPose keypoint files with a COLMAP, YAML or studio calibration;
# the output camera; bad inputs (non-image file, size mismatch, unknown camera, YAML missing keys).
. "$(dirname "$0")/lib.sh"
export LC_ALL=C
check_tool_contract hfc-undistort
U=$(tool hfc-undistort)
RIG="$HFC_SOURCE_DIR/tests/cli/data/colmap_rig"   # cam00: OPENCV 640x480, k1 = -0.266

oiiotool --pattern checker:width=40:height=40 640x480 3 -d uint8 -o "$T/a.png" >/dev/null 2>&1
cp "$T/a.png" "$T/b.png"
expect_ok "$U" -q --calib "$RIG" --camera cam00 -o "$T/out" "$T/a.png" "$T/b.png"
assert_file "$T/out/a.png"
assert_file "$T/out/b.png"
# The output camera: PINHOLE, same fx fy cx cy, camera_id 1.
assert_grep '^1 PINHOLE 640 480 535.91573396163199 536.12340000000006 342.78315473308373 236.07082909788173$' "$T/out/cameras.txt"
# Barrel distortion undone with the same K: the corners come from outside the source (black).
corner=$(oiiotool "$T/out/a.png" --cut 4x4+0+0 --printstats 2>/dev/null | awk '/Stats Max:/ { print $3 + $4 + $5; exit }')
assert_near "${corner:-255}" 0 0 "corner value (0..255)"
centre=$(oiiotool "$T/out/a.png" --cut 40x40+300+220 --printstats 2>/dev/null | awk '/Stats Max:/ { print $3; exit }')
if awk -v c="${centre:-0}" 'BEGIN { exit !(c > 0.5) }'; then pass; else fail "centre is black ($centre)"; fi
# --alpha 0: the output camera sees only valid pixels: a white image stays white everywhere.
oiiotool --pattern constant:color=1,1,1 640x480 3 -d uint8 -o "$T/white.png" >/dev/null 2>&1
expect_ok "$U" -q --calib "$RIG" --camera cam00 --alpha 0 -o "$T/out0" "$T/white.png"
assert_grep '^1 PINHOLE 640 480 ' "$T/out0/cameras.txt"
if ! grep -q ' 535.91573396163199 ' "$T/out0/cameras.txt"; then pass; else fail "alpha 0 kept fx"; fi
lo=$(oiiotool "$T/out0/white.png" --printstats 2>/dev/null | awk '/Stats Min:/ { m = $3; if ($4 < m) m = $4; if ($5 < m) m = $5; print m; exit }')
assert_near "${lo:-0}" 255 1 "darkest pixel with alpha 0 (0..255)"

# ---- keypoints: OpenPose JSON, OpenCV pixel convention (centre of the top-left pixel at 0) ----
pose="342.28315473308373, 235.57082909788173, 0.9"      # the principal point: stays put
pose="$pose, 0, 0, 0"                                    # not detected: stays (0, 0, 0)
pose="$pose, 600, 400, 0.5"                              # off-centre: moves outwards (barrel)
for i in $(seq 4 25); do pose="$pose, 0, 0, 0"; done
printf '{"version":1.3,"people":[{"person_id":[-1],"pose_keypoints_2d":[%s],"face_keypoints_2d":[],"hand_left_keypoints_2d":[],"hand_right_keypoints_2d":[]}]}\n' "$pose" >"$T/k_keypoints.json"
expect_ok "$U" -q --calib "$RIG" --camera cam00 -o "$T/kout" "$T/k_keypoints.json"
assert_file "$T/kout/k_keypoints.json"
vals=$(tr -d '\n ' <"$T/kout/k_keypoints.json" | sed 's/.*"pose_keypoints_2d":\[\([^]]*\)\].*/\1/' | tr ',' ' ')
set -- $vals
assert_near "$1" 342.28315473308373 1e-3 "x at the principal point"
assert_near "$2" 235.57082909788173 1e-3 "y at the principal point"
assert_near "$3" 0.9 1e-6 "confidence kept"
assert_near "$4" 0 0 "zero x"
assert_near "$5" 0 0 "zero y"
if awk -v x="$7" -v y="$8" 'BEGIN { exit !(x > 600.5 && y > 400.5) }'; then pass; else fail "keypoint did not move outwards: $7 $8"; fi
assert_near "$9" 0.5 1e-6 "confidence kept"

# ---- calibration sources: studio calib/ and EasyMocap YAML give the same camera ----
mkdir -p "$T/studio/calib"; cp "$RIG"/*.txt "$T/studio/calib/"
expect_ok "$U" -q --calib "$T/studio" --camera cam00 -o "$T/out_s" "$T/a.png"
if cmp -s "$T/out/a.png" "$T/out_s/a.png"; then pass; else fail "studio calibration differs"; fi
expect_ok "$(tool hfc-calib)" convert -q --names folder "$RIG" -o "$T/yml"
expect_ok "$U" -q --calib "$T/yml" --camera cam00 -o "$T/out_y" "$T/a.png"
if cmp -s "$T/out/a.png" "$T/out_y/a.png"; then pass; else fail "YAML calibration differs"; fi

# ---- bad inputs: one line naming the file, exit 1, nothing written ----
echo "not an image" >"$T/notes.png"
expect_fail '^hfc-undistort: .*/notes.png: not a PNG file$' "$U" --calib "$RIG" --camera cam00 -o "$T/bad1" "$T/a.png" "$T/notes.png"
assert_no_file "$T/bad1"
oiiotool --create 320x240 3 -d uint8 -o "$T/small.png" >/dev/null 2>&1
expect_fail 'small.png: 320x240, but the calibration of camera cam00 is 640x480$' "$U" --calib "$RIG" --camera cam00 -o "$T/bad2" "$T/small.png"
assert_no_file "$T/bad2"
expect_fail 'no camera "cam09"' "$U" --calib "$RIG" --camera cam09 -o "$T/bad3" "$T/a.png"
mkdir -p "$T/ybad"
awk '/^K_cam00:/ { skip = 1; next } skip && /^[A-Za-z]/ { skip = 0 } !skip' "$T/yml/intri.yml" >"$T/ybad/intri.yml"
expect_fail '^hfc-undistort: .*ybad/intri.yml: .*K_cam00' "$U" --calib "$T/ybad" --camera cam00 -o "$T/bad4" "$T/a.png"
assert_no_file "$T/bad4"
expect_fail '/nocalib: no such folder$' "$U" --calib "$T/nocalib" --camera cam00 -o "$T/bad5" "$T/a.png"
printf '{"people": [' >"$T/cut_keypoints.json"
expect_fail 'cut_keypoints.json' "$U" --calib "$RIG" --camera cam00 -o "$T/bad6" "$T/cut_keypoints.json"
assert_no_file "$T/bad6"
mkdir -p "$T/x"; cp "$T/a.png" "$T/x/a.png"
expect_fail 'would both write' "$U" --calib "$RIG" --camera cam00 -o "$T/bad7" "$T/a.png" "$T/x/a.png"
assert_no_temp "$T"
finish
