#!/usr/bin/env bash
# Makefile.pipeline's honesty about inputs and outputs, on a small synthetic studio whose path
# has spaces: after a complete `dataset`, `make -q dataset` says up to date; touching one image
# (images/cam01/000003.png) rebuilds exactly the files that depend on it and nothing else; CAM=
# and FRAME= run one item; help lists the targets.
. "$(dirname "$0")/lib.sh"
[ -n "${HFC_DATA_DIR:-}" ] && [ -f "$HFC_DATA_DIR/makehuman/mesh/base.obj" ] ||
  { echo "SKIP: HFC_DATA_DIR (MakeHuman assets) missing"; exit 77; }
S="$T/my studio"
OPTS="--cameras 8 --frames 4 --size 128x128 --scan-frames 1 --board-frames 0"
MK=(make -s -f "$HFC_SOURCE_DIR/Makefile.pipeline" STUDIO="$S" SYNTH_OPTS="$OPTS" THREADS=1
    TEMPLATE_VERTICES=1500 CHAMFER_POINTS=1500 HFC_BUILD_DIR="$(dirname "$HFC_BIN")")

expect_ok "${MK[@]}" help
for t in synth calib masks dt keypoints mvs chamfer template rig lighting dataset demo clean; do
  assert_grep "^  $t " "$LAST_STDOUT"
done
assert_grep 'CAMERAS=cam00 cam01 cam02 cam03 cam04 cam05 cam06 cam07 \(8\)' "$LAST_STDOUT"

# One item: a single mask, nothing else.
expect_ok "${MK[@]}" masks CAM=cam02 FRAME=1
assert_file "$S/masks/cam02/000001.png"
n=$(find "$S/masks" -name '*.png' | wc -l)
assert_near "$n" 1 0 "(masks made by CAM=cam02 FRAME=1)"
expect_fail 'CAM=cam09 is not one of the cameras' "${MK[@]}" masks CAM=cam09

expect_ok "${MK[@]}" -j2 dataset
expect_ok "${MK[@]}" -q dataset
for f in calib/cameras.txt masks/cam01/000003.png dt/cam01/000003.exr keypoints/cam01/000003_keypoints.json lighting.txt; do
  assert_file "$S/$f"
done
# Which per-frame stages this checkout has (they join the dataset as their tools land).
want="dt/cam01/000003.exr lighting.txt masks/cam01/000003.png"
[ -f "$S/mvs/000003.ply" ] && want="$want mvs/000003.ply"
[ -f "$S/chamfer/000003.ply" ] && want="$want chamfer/000003.ply"
want=$(printf '%s\n' $want | sort | tr '\n' ' ')

sleep 1.1 # mtime granularity of some file systems
touch "$S/images/cam01/000003.png"
touch "$T/marker"
sleep 1.1
expect_ok "${MK[@]}" -j2 dataset
got=$(cd "$S" && find . -type f -newer "$T/marker" ! -name '.*' | sed 's|^\./||' | sort | tr '\n' ' ')
if [ "$got" = "$want" ]; then pass; else fail "rebuilt after touching images/cam01/000003.png: '$got', want '$want'"; fi
expect_ok "${MK[@]}" -q dataset
# The link that let make work on a path with spaces points at the studio.
assert_file "$S/calib/images.txt"
expect_ok "${MK[@]}" clean
assert_no_file "$S"
finish
