#!/usr/bin/env bash
# Integration test: the demo pipeline (Makefile.pipeline) on a small synthetic studio (hfc-synth,
# 2 cameras x 2 frames). Checks that it completes, that the masks agree with the studio's
# ground-truth masks, that the distance transforms are zero on the contour, the contact sheet's
# size, that a second make is a no-op (make -q), that an interrupted run (a deleted output) is
# repaired by running make again, that other synth options make the studio out of date, that
# help lists the targets and the derived cameras and frames, and that clean removes the studio.
. "$(dirname "$0")/lib.sh"
command -v oiiotool >/dev/null || { echo "SKIP: oiiotool missing"; exit 77; }
[ -n "${HFC_DATA_DIR:-}" ] && [ -f "$HFC_DATA_DIR/makehuman/mesh/base.obj" ] ||
  { echo "SKIP: HFC_DATA_DIR (MakeHuman assets) missing"; exit 77; }
S=$T/studio
OPTS="--cameras 2 --frames 2 --size 256x256 --scan-frames 0 --board-frames 0"
MK=(make -s -f "$HFC_SOURCE_DIR/Makefile.pipeline" STUDIO="$S" SYNTH_OPTS="$OPTS"
    CONTACT_TILE=128x128 THREADS=2 HFC_BUILD_DIR="$(dirname "$HFC_BIN")")

expect_ok "${MK[@]}" help
assert_grep '^  demo-files ' "$LAST_STDOUT"
assert_grep '^  clean ' "$LAST_STDOUT"
assert_grep 'CAMERAS=cam00 cam01 \(' "$LAST_STDOUT"
assert_grep 'FRAMES=000000 000001 \(' "$LAST_STDOUT"

expect_ok "${MK[@]}" demo
assert_grep 'demo: done' "$LAST_STDOUT"
assert_grep '^  images/ +2 cameras x 2 frames' "$LAST_STDOUT"
# The summary's mask accuracy: the fraction of pixels where hfc-key's mask differs from the
# exact mask, mean and worst over the 4 views (oiiotool --diff): only the outline may differ.
acc=$(sed -nE 's/^  mask accuracy: ([0-9.]+)% of pixels differ from gt\/masks \(mean over 4 views, worst ([0-9.]+)%\)$/\1 \2/p' "$LAST_STDOUT")
assert_near "$(echo "${acc:-100 100}" | cut -d' ' -f1)" 0 0.5 "(mask vs GT mask: mean % of pixels)"
assert_near "$(echo "${acc:-100 100}" | cut -d' ' -f2)" 0 1.0 "(mask vs GT mask: worst view %)"
assert_file "$S/calib/images.txt"
assert_file "$S/calib/cameras.txt"
assert_no_file "$S/images/cam02"
assert_no_file "$S/images/cam00/000002.png"
V="cam00/000000 cam00/000001 cam01/000000 cam01/000001"
for v in $V; do
  assert_file "$S/images/$v.png"
  assert_file "$S/gt/masks/$v.png"
  assert_file "$S/masks/$v.png"
  assert_file "$S/dt/$v.exr"
done
# Every distance transform's minimum is 0 (contour pixels), and the contact sheet's size: one
# oiiotool run (a tool start costs up to a second here).
assert_file "$S/contact.png"
info=$(cd "$S" && oiiotool --stats $(for v in $V; do echo "dt/$v.exr"; done) contact.png)
mins=$(echo "$info" | awk '/Stats Min/ { print $3 }')
assert_near "$(echo "$mins" | wc -l)" 5 0 "(statistics for 4 DTs and the contact sheet)"
for m in $(echo "$mins" | head -4); do assert_near "$m" 0 1e-6 "(DT minimum)"; done
size=$(echo "$info" | grep '^contact.png' | grep -Eo '[0-9]+ x +[0-9]+' | tr -d ' ')
# 4 columns (2 cameras x 2 frames) x 3 rows (images, masks, DTs) of 128 px tiles, 4 px margins.
if [ "$size" = "532x400" ]; then pass; else fail "contact sheet size $size, want 532x400"; fi

# Up to date: nothing left to do.
expect_ok "${MK[@]}" -q demo-files

# Interrupted work is repaired: remove one mask, make redoes it (and what depends on it).
rm "$S/masks/cam01/000001.png"
expect_ok "${MK[@]}" demo-files
assert_file "$S/masks/cam01/000001.png"
expect_ok "${MK[@]}" -q demo-files
# An interrupted synth run (no stamp) starts the studio again.
rm "$S/.synth-done"
"${MK[@]}" -q demo-files >/dev/null 2>&1
rc=$?
if [ $rc -eq 1 ]; then pass; else fail "make -q after a lost synth stamp: rc $rc, want 1"; fi

# Other synth options: the studio is out of date.
"${MK[@]}" -q demo-files >/dev/null 2>&1 SYNTH_OPTS="$OPTS --seed 2"
rc=$?
if [ $rc -eq 1 ]; then pass; else fail "make -q with other SYNTH_OPTS: rc $rc, want 1"; fi

expect_ok "${MK[@]}" clean
assert_no_file "$S"
finish
