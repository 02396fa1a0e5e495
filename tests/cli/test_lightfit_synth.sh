#!/usr/bin/env bash
# Issue 3, criterion 5: hfc-lightfit on a synthetic studio (hfc-synth, tiny preset, with its
# sensor noise and 3x3 anti-aliasing) recovers each camera's 27 SH coefficients.
#   - GT geometry (gt/meshes + gt/albedo.png), --ssaa 3 as the renderer: every camera within 2%
#     (relative L2 over the 27 numbers) and the re-rendered residual within 1.05x of the truth's.
#   - Estimated geometry: the posed template (gt/character.glb with gt/params, so without the
#     wrinkles and the skirt lag) and the GT masks: the error is reported, with a loose guard.
. "$(dirname "$0")/lib.sh"
export LC_ALL=C
if [ -z "${HFC_DATA_DIR:-}" ]; then echo "HFC_DATA_DIR not set: skipped"; exit 77; fi
S="$T/studio"
expect_ok "$(tool hfc-synth)" -o "$S" --board-frames 0 --scan-frames 0 --threads 2
L=$(tool hfc-lightfit)

check() { # $1: label, $2: max coefficient error, $3: max rms ratio
  n=$(grep -c '^camera ' "$LAST_STDOUT")
  [ "$n" -eq 4 ] && pass || fail "$1: expected 4 cameras, got $n"
  while read -r _ id folder _ err _ _ _ _ _ ratio; do
    echo "$1 camera $id $folder: coefficient error $err, rms ratio $ratio"
    awk -v e="$err" -v m="$2" 'BEGIN { exit !(e <= m) }' && pass || fail "$1 camera $id: error $err > $2"
    awk -v r="$ratio" -v m="$3" 'BEGIN { exit !(r <= m) }' && pass || fail "$1 camera $id: ratio $ratio > $3"
  done <"$LAST_STDOUT"
}

expect_ok "$L" --studio "$S" --masks gt/masks --meshes gt/meshes/%06d.ply --albedo gt/albedo.png \
  --ssaa 3 --frames 0-9 --compare gt/lighting.txt -o "$T/fit_gt.txt"
check "GT geometry" 0.02 1.05

expect_ok "$L" --studio "$S" --masks gt/masks --character gt/character.glb \
  --params gt/params/%06d.json --ssaa 3 --frames 0-9 --compare gt/lighting.txt -o "$T/fit_template.txt"
check "posed template" 0.15 1.05

# The fitted file is a lighting file hfc-lightfit can compare against itself: error 0.
expect_ok "$L" --studio "$S" --masks gt/masks --meshes gt/meshes/%06d.ply --albedo gt/albedo.png \
  --ssaa 3 --frames 0-9 --compare "$T/fit_gt.txt" -o "$T/fit_again.txt"
check "self" 1e-9 1.000001
finish
