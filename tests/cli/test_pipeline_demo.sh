#!/usr/bin/env bash
# Integration test: the demo pipeline (Makefile.pipeline) on a tiny procedural studio.
# Checks that it completes, that the masks agree with the ground-truth alpha, that the distance
# transforms are zero on the contour, that a second make is a no-op (make -q), and that an
# interrupted run (a deleted output) is repaired by running make again.
. "$(dirname "$0")/lib.sh"
command -v oiiotool >/dev/null || { echo "SKIP: oiiotool missing"; exit 77; }
S=$T/studio
MK=(make -s -f "$HFC_SOURCE_DIR/Makefile.pipeline" STUDIO="$S" N_FRAMES=2 FRAME_SIZE=256x256
    THREADS=2 HFC_BUILD_DIR="$(dirname "$HFC_BIN")")

expect_ok "${MK[@]}" demo
assert_grep 'demo: done' "$LAST_STDOUT"
for i in 0000 0001; do
  assert_file "$S/greenscreen/frame_$i.png"
  assert_file "$S/masks/frame_$i.png"
  assert_file "$S/despill/frame_$i.png"
  assert_file "$S/dt/frame_$i.exr"
  # Mean |mask - ground-truth alpha| over the image: only boundary pixels may differ.
  err=$(oiiotool "$S/masks/frame_$i.png" "$S/greenscreen/alpha_$i.png" --diff 2>&1 |
        awk '/Mean error/ { print $4 }')
  assert_near "${err:-1}" 0 0.01 "(mask vs GT alpha mean error, frame $i)"
  # The distance transform's minimum is 0 (contour pixels) and it is finite.
  min=$(oiiotool --stats "$S/dt/frame_$i.exr" | awk '/Stats Min/ { print $3 }')
  assert_near "${min:-9}" 0 1e-6 "(DT minimum, frame $i)"
done
assert_file "$S/contact.png"
size=$(oiiotool --info "$S/contact.png" | grep -Eo '[0-9]+ x +[0-9]+' | tr -d ' ')
# 2 columns x 3 rows of 256 px tiles with 4 px margins.
if [ "$size" = "524x784" ]; then pass; else fail "contact sheet size $size, want 524x784"; fi

# Up to date: nothing left to do.
expect_ok "${MK[@]}" -q demo-files

# Interrupted work is repaired: remove one mask, make redoes it (and what depends on it).
rm "$S/masks/frame_0001.png"
expect_ok "${MK[@]}" demo
assert_file "$S/masks/frame_0001.png"
expect_ok "${MK[@]}" -q demo-files
finish
