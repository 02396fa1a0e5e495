#!/usr/bin/env bash
# COLMAP compatibility (acceptance test of io/hfc_colmap): models written by our code are read
# by the real `colmap` and vice versa, with every value preserved.
#   1. our text    -> colmap BIN -> our binary reader
#   2. colmap BIN  -> colmap TXT -> our text reader
#   3. our binary  -> colmap TXT -> our text reader
# COLMAP writes images and points in hash-map order and normalises quaternions when it reads
# them, so models are compared by id, and quaternions after normalisation (|dq| <= 1e-15); every
# other value must match to the last bit (both sides print %.17g).
. "$(dirname "$0")/lib.sh"
if ! command -v colmap >/dev/null 2>&1; then
  echo "SKIP: the colmap binary is not installed (COLMAP 3.8 CLI needed for this test)"
  exit 77
fi
export LC_ALL=C
CAMCONV=$(tool hfc-camconv)
SRC="$HFC_SOURCE_DIR/tests/cli/data/colmap_model"

# Prints "" when the text models in $1 and $2 agree, else the first difference.
model_diff() {
  local k
  for k in cameras points3D; do
    awk -v what="$k" '
      FNR == 1 { f++ }
      /^#/ || NF == 0 { next }
      { $1 = $1; if ((f, $1) in L) { print what ": duplicate id " $1; exit }
        L[f, $1] = $0; ids[$1] = 1 }
      END { for (i in ids) if (L[1, i] != L[2, i]) { print what " " i ": <" L[1, i] "> vs <" L[2, i] ">"; exit } }
    ' "$1/$k.txt" "$2/$k.txt"
  done
  awk -v tol=1e-15 '
    FNR == 1 { f++; want = 0 }
    /^#/ { next }
    want { $1 = $1; P[f, id] = $0; want = 0; next }
    NF == 0 { next }
    { id = $1; want = 1; ids[id] = 1
      n = sqrt($2 * $2 + $3 * $3 + $4 * $4 + $5 * $5)
      for (k = 2; k <= 5; k++) Q[f, id, k] = $k / n
      rest = ""; for (k = 6; k <= NF; k++) rest = rest " " $k
      R[f, id] = rest }
    END {
      for (i in ids) {
        if (R[1, i] != R[2, i]) { print "image " i ": <" R[1, i] "> vs <" R[2, i] ">"; exit }
        if (P[1, i] != P[2, i]) { print "image " i " points2D differ"; exit }
        for (k = 2; k <= 5; k++) { d = Q[1, i, k] - Q[2, i, k]; if (d < 0) d = -d
          if (d > tol) { print "image " i ": quaternion element " k - 1 " differs by " d; exit } }
      }
    }' "$1/images.txt" "$2/images.txt"
}

expect_same() {
  local d
  d=$(model_diff "$1" "$2")
  if [ -z "$d" ]; then pass; else fail "$3: $d"; fi
}

convert() { colmap model_converter --input_path "$1" --output_path "$2" --output_type "$3" >"$T/colmap.log" 2>&1; }

# Our text writer.
expect_ok "$CAMCONV" -q -t txt "$SRC" "$T/ours"
for f in cameras images points3D; do assert_file "$T/ours/$f.txt"; done
# The input had 6 cameras, 4 images, 3 points: all present.
assert_near "$(grep -vc '^#' "$T/ours/cameras.txt")" 6 0

# 1. our text -> colmap BIN -> our binary reader.
mkdir -p "$T/cbin" "$T/back1" "$T/ctxt" "$T/back2" "$T/obin" "$T/otxt"
if convert "$T/ours" "$T/cbin" BIN; then pass; else fail "colmap could not read our text: $(tail -3 "$T/colmap.log")"; fi
expect_ok "$CAMCONV" -q -t txt "$T/cbin" "$T/back1"
expect_same "$T/ours" "$T/back1" "our text -> colmap BIN -> our reader"

# 2. colmap BIN -> colmap TXT -> our text reader.
if convert "$T/cbin" "$T/ctxt" TXT; then pass; else fail "colmap BIN -> TXT failed"; fi
expect_same "$T/ours" "$T/ctxt" "colmap's own text vs ours"
expect_ok "$CAMCONV" -q -t txt "$T/ctxt" "$T/back2"
expect_same "$T/ours" "$T/back2" "colmap TXT -> our reader"

# 3. our binary -> colmap TXT -> our text reader.
expect_ok "$CAMCONV" -q -t bin "$T/ours" "$T/obin"
if convert "$T/obin" "$T/otxt" TXT; then pass; else fail "colmap could not read our binary: $(tail -3 "$T/colmap.log")"; fi
expect_same "$T/ours" "$T/otxt" "our binary -> colmap TXT"
# Same bytes per record: our binary and COLMAP's have the same size.
assert_near "$(stat -c %s "$T/obin/images.bin")" "$(stat -c %s "$T/cbin/images.bin")" 0
assert_near "$(stat -c %s "$T/obin/points3D.bin")" "$(stat -c %s "$T/cbin/points3D.bin")" 0
assert_near "$(stat -c %s "$T/obin/cameras.bin")" "$(stat -c %s "$T/cbin/cameras.bin")" 0

# The unnormalised quaternion (2, 0, 0, 0) of image 7 comes back from COLMAP as (1, 0, 0, 0).
assert_grep '^7 1 0 0 0 0.5 0.25 0.125 1 cam03/frame_000001.jpg$' "$T/ctxt/images.txt"
assert_grep '^7 2 0 0 0 ' "$T/ours/images.txt"

# The compare itself notices a one-digit change.
cp -r "$T/ours" "$T/tampered"
sed -i 's/^5 OPENCV 640 480 535.91573396163199/5 OPENCV 640 480 535.91573396163198/' "$T/tampered/cameras.txt"
if [ -n "$(model_diff "$T/ours" "$T/tampered")" ]; then pass; else fail "model_diff missed a change"; fi
cp "$T/ours/cameras.txt" "$T/tampered/cameras.txt"
sed -i 's/ 0.30000000000000004 -0.10000000000000001 / 0.30000000000000009 -0.10000000000000001 /' "$T/tampered/images.txt"
if [ -n "$(model_diff "$T/ours" "$T/tampered")" ]; then pass; else fail "model_diff missed a tvec change"; fi
cp "$T/ours/images.txt" "$T/tampered/images.txt"
sed -i 's/^2 0.97952763689530375 /2 0.97952763689540375 /' "$T/tampered/images.txt"
if [ -n "$(model_diff "$T/ours" "$T/tampered")" ]; then pass; else fail "model_diff missed a quaternion change"; fi
finish
