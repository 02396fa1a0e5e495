#!/usr/bin/env bash
# hfc-synth: contract, the documented studio layout, determinism for a seed, bad options (exit 2),
# an unwritable output (one clean line, exit 1), and --preview on an existing studio.
. "$(dirname "$0")/lib.sh"
S=$(tool hfc-synth)
if [ -z "${HFC_DATA_DIR:-}" ] || [ ! -d "$HFC_DATA_DIR/makehuman" ]; then
  echo "HFC_DATA_DIR with makehuman/ not set: skipped"
  exit 77
fi

check_tool_contract hfc-synth

# A small run of the tiny preset (4 cameras, 256x256) with 2 frames keeps the test short; the
# layout does not depend on the frame count.
SMALL=(--frames 2 --board-frames 2 --threads 2)
expect_ok "$S" -o "$T/a" "${SMALL[@]}" --seed 5
for f in calib/cameras.txt calib/images.txt calib/points3D.txt calib/intri.yml calib/extri.yml \
  images/cam00/000000.png images/cam03/000001.png \
  scan/calib/cameras.txt scan/images/cam02/000000.png \
  boards/chessboard/images/cam00/000000.png boards/chessboard/gt/board.json \
  boards/charuco/images/cam03/000001.png boards/charuco/gt/board.json \
  gt/masks/cam00/000000.png gt/masks/cam03/000001.png gt/meshes/000000.ply gt/meshes/000001.ply \
  gt/points/000001.ply gt/keypoints/cam02/000001_keypoints.json gt/lighting.txt \
  gt/params/000000.json gt/params/names.json gt/albedo.png \
  scan/gt/masks/cam01/000000.png scan/gt/meshes/000000.ply scan/gt/params/000000.json; do
  assert_file "$T/a/$f"
done
assert_no_file "$T/a/images/cam04"
assert_no_file "$T/a/images/cam00/000002.png"
assert_no_temp "$T/a"
# One COLMAP camera per physical camera, one image per camera and frame named camXX/NNNNNN.png.
n_cams=$(grep -vc '^#' "$T/a/calib/cameras.txt")
[ "$n_cams" -eq 4 ] && pass || fail "cameras.txt has $n_cams cameras, want 4"
assert_grep '^1 PINHOLE 256 256 ' "$T/a/calib/cameras.txt"
n_img=$(grep -Ec ' cam0[0-3]/00000[01]\.png$' "$T/a/calib/images.txt")
[ "$n_img" -eq 8 ] && pass || fail "images.txt has $n_img camXX/NNNNNN.png images, want 8"
# Images are 8-bit RGB of the requested size.
if command -v oiiotool >/dev/null; then
  oiiotool --info "$T/a/images/cam01/000000.png" >"$T/info.txt"
  assert_grep '256 x +256, 3 channel, uint8' "$T/info.txt"
fi
# GT masks are 0/255 one-channel 8-bit; the lighting file has one line per camera.
if command -v oiiotool >/dev/null; then
  oiiotool --info -v "$T/a/gt/masks/cam00/000000.png" >"$T/info.txt"
  assert_grep '256 x +256, 1 channel, uint8' "$T/info.txt"
fi
assert_grep '^# hifecap SH lighting v1' "$T/a/gt/lighting.txt"
n_light=$(grep -vc '^#' "$T/a/gt/lighting.txt")
[ "$n_light" -eq 4 ] && pass || fail "lighting.txt has $n_light cameras, want 4"
# Keypoint files are valid OpenPose JSON (hfc-kpconv validates them).
expect_ok "$(tool hfc-kpconv)" -O "$T/kp" "$T/a/gt/keypoints/cam00/000000_keypoints.json"
assert_grep '"pose_keypoints_2d":\[' "$T/a/gt/keypoints/cam00/000000_keypoints.json"
# GT surface points: a binary PLY with a few thousand points.
n_pts=$(head -c 400 "$T/a/gt/points/000000.ply" | sed -n 's/^element vertex \([0-9]*\).*/\1/p')
[ "${n_pts:-0}" -gt 2000 ] && pass || fail "gt/points/000000.ply has ${n_pts:-no} points"
# COLMAP itself reads the model.
if command -v colmap >/dev/null; then
  mkdir -p "$T/colmap_out"
  expect_ok colmap model_converter --input_path "$T/a/calib" --output_path "$T/colmap_out" \
    --output_type BIN
fi

# Determinism: the same seed gives identical files, whatever the thread count.
expect_ok "$S" -o "$T/b" --frames 2 --board-frames 2 --threads 1 --seed 5
(cd "$T/a" && find . -type f | sort | xargs sha256sum) >"$T/a.sum"
(cd "$T/b" && find . -type f | sort | xargs sha256sum) >"$T/b.sum"
if cmp -s "$T/a.sum" "$T/b.sum"; then pass; else fail "two runs with seed 5 differ: $(diff "$T/a.sum" "$T/b.sum" | head -4)"; fi
# ... and another seed changes the images.
expect_ok "$S" -o "$T/c" --frames 1 --board-frames 0 --scan-frames 0 --seed 6
if cmp -s "$T/a/images/cam00/000000.png" "$T/c/images/cam00/000000.png"; then
  fail "seeds 5 and 6 gave the same image"
else pass; fi

# Bad options: exit 2 with one line naming the option, nothing written.
for bad in "--cameras 0" "--size 64" "--jpeg 101" "--preset huge" "--clothing cape"; do
  # shellcheck disable=SC2086
  "$S" -o "$T/bad" $bad >"$LAST_STDOUT" 2>"$LAST_STDERR"
  rc=$?
  [ $rc -eq 2 ] && pass || fail "$bad: exit $rc, want 2"
  [ "$(wc -l <"$LAST_STDERR")" -eq 1 ] && grep -q '^hfc-synth: ' "$LAST_STDERR" && pass ||
    fail "$bad: stderr $(cat "$LAST_STDERR")"
done
expect_fail '^hfc-synth: -o STUDIO_DIR is required' "$S"
expect_fail 'needs --preview' "$S" "$T/a"
expect_fail '^hfc-synth: --clean contradicts' "$S" -o "$T/bad" --clean --noise 0.1
assert_no_file "$T/bad"

# A missing clip: exit 1, one line naming it.
expect_fail '^hfc-synth: .*no-such-clip\.bvh' "$S" -o "$T/e" --clip "$T/no-such-clip.bvh" --frames 1

# Unwritable output: one clean line, exit 1.
mkdir -p "$T/ro"
chmod 555 "$T/ro"
run_as_nobody "$S" -o "$T/ro/studio" --frames 1 --cameras 1 --size 32x32 --board-frames 0 \
  --scan-frames 0 >"$LAST_STDOUT" 2>"$LAST_STDERR"
rc=$?
[ $rc -eq 1 ] && pass || fail "unwritable output: exit $rc, want 1"
[ "$(wc -l <"$LAST_STDERR")" -eq 1 ] && grep -q '^hfc-synth: .*ro/studio' "$LAST_STDERR" && pass ||
  fail "unwritable output: stderr $(cat "$LAST_STDERR")"
assert_no_file "$T/ro/studio"

# --preview of an existing studio (and of its board sequence): 2 x 2 tiles of 256 px wide.
expect_ok "$S" --preview "$T/sheet.png" "$T/a"
assert_file "$T/sheet.png"
expect_ok "$S" --preview "$T/sheet2.png" --preview-frame 1 --preview-tile 64 "$T/a/boards/charuco"
if command -v oiiotool >/dev/null; then
  oiiotool --info "$T/sheet.png" >"$T/info.txt"
  assert_grep '524 x +524, 3 channel, uint8' "$T/info.txt"
  oiiotool --info "$T/sheet2.png" >"$T/info.txt"
  assert_grep '140 x +140, 3 channel' "$T/info.txt"
fi
expect_fail '^hfc-synth: .*000009\.png: no such file' "$S" --preview "$T/x.png" --preview-frame 9 "$T/a"
assert_no_file "$T/x.png"
expect_fail '^hfc-synth: .*no camXX folders|no such folder' "$S" --preview "$T/x.png" "$T/ro"

finish
