#!/usr/bin/env bash
# CLI test of hfc-charconv: conversions between .glb and .gltf with value checks, and hostile
# character files.
. "$(dirname "$0")/lib.sh"
C=$(tool hfc-charconv)
S="$HFC_SOURCE_DIR/tests/fuzz/corpus/gltf"
check_tool_contract hfc-charconv

# A foreign skinned triangle (.gltf, buffer in a data: URI) into our format and back.
expect_ok "$C" "$S/tiny.gltf" -o "$T/tiny.glb" --info
assert_grep '^vertices: 3$' "$LAST_STDOUT"
assert_grep '^joints: 2$' "$LAST_STDOUT"
assert_grep '^root: j0$' "$LAST_STDOUT"
assert_grep '^bounds: 0 0 0 \.\. 1 1 0$' "$LAST_STDOUT"
assert_file "$T/tiny.glb"
assert_grep '"hifecap":\{"version":1' "$T/tiny.glb"
expect_ok "$C" "$T/tiny.glb" -o "$T/tiny2.gltf"
assert_file "$T/tiny2.gltf"
assert_file "$T/tiny2.bin"
assert_grep '"uri":"tiny2.bin"' "$T/tiny2.gltf"
# .gltf -> .glb of the same character gives the same bytes as the first .glb.
expect_ok "$C" "$T/tiny2.gltf" -o "$T/tiny3.glb"
if cmp -s "$T/tiny.glb" "$T/tiny3.glb"; then pass; else fail "glb -> gltf -> glb changed bytes"; fi

# Every field of our format (graph, landmarks, blendshapes, texture) survives a conversion.
expect_ok "$C" "$S/hifecap_full.glb" -o "$T/full.gltf"
expect_ok "$C" "$T/full.gltf" -o "$T/full.glb" --info
assert_grep '^influences: 5$' "$LAST_STDOUT"
assert_grep '^graph_nodes: 2$' "$LAST_STDOUT"
assert_grep '^landmarks: 2$' "$LAST_STDOUT"
assert_grep '^blendshapes: 2 \(5 deltas\)$' "$LAST_STDOUT"
assert_grep '^texture: 4x3, 3 channels$' "$LAST_STDOUT"
if cmp -s "$S/hifecap_full.glb" "$T/full.glb"; then pass; else fail "full.glb changed bytes"; fi

if [ -n "${HFC_DATA_DIR:-}" ] && [ -f "$HFC_DATA_DIR/khronos_gltf_rigged/CesiumMan.glb" ]; then
  expect_ok "$C" "$HFC_DATA_DIR/khronos_gltf_rigged/CesiumMan.glb" -o "$T/cesium.glb" --info
  assert_grep '^vertices: 3273$' "$LAST_STDOUT"
  assert_grep '^joints: 19$' "$LAST_STDOUT"
  assert_grep '^texture: 1024x1024, 3 channels$' "$LAST_STDOUT"
  h=$(awk '/^bounds:/ { print $7 }' "$LAST_STDOUT")
  assert_near "$h" 1.50655 1e-4 "(CesiumMan height)"
fi

# A MakeHuman folder with a rig and clothing, written and read back.
if [ -n "${HFC_DATA_DIR:-}" ] && [ -f "$HFC_DATA_DIR/makehuman/mesh/base.obj" ]; then
  expect_ok "$C" "$HFC_DATA_DIR/makehuman" --rig cmu_mb --clothing skirt -o "$T/mh.glb"
  expect_ok "$C" "$T/mh.glb" --info
  assert_grep '^vertices: 14100$' "$LAST_STDOUT"
  assert_grep '^joints: 31$' "$LAST_STDOUT"
  assert_grep '^landmarks: 137$' "$LAST_STDOUT"
  assert_grep '^blendshapes: 34 ' "$LAST_STDOUT"
  h=$(awk '/^bounds:/ { print $7 - $3 }' "$LAST_STDOUT")
  assert_near "$h" 1.66589 1e-4 "(MakeHuman height in metres)"
  expect_fail "^hfc-charconv: makehuman: unknown rig 'nope'" \
    "$C" "$HFC_DATA_DIR/makehuman" --rig nope -o "$T/never.glb"
fi

# Hostile inputs: one line naming the file, exit 1, no output, an existing output untouched.
cp "$T/tiny.glb" "$T/keep.glb"
snapshot "$T/keep.glb"
expect_fail "^hfc-charconv: .*noskin.gltf: no skin: hifecap needs a skinned mesh$" \
  "$C" "$S/noskin.gltf" -o "$T/keep.glb"
expect_fail "^hfc-charconv: .*cycle.glb: node graph has a cycle through node [0-9]+$" \
  "$C" "$S/cycle.glb" -o "$T/keep.glb"
expect_fail "^hfc-charconv: .*truncated.glb: truncated GLB \(header says 1368 bytes, file has 684\)$" \
  "$C" "$S/truncated.glb" -o "$T/keep.glb"
printf 'not a model at all' >"$T/text.glb"
expect_fail "^hfc-charconv: .*text.glb: not a glTF file" "$C" "$T/text.glb" -o "$T/keep.glb"
head -c 30 "$S/tiny.glb" >"$T/cut.glb"
expect_fail "^hfc-charconv: .*cut.glb: truncated GLB" "$C" "$T/cut.glb" -o "$T/keep.glb"
: >"$T/empty.glb"
expect_fail "^hfc-charconv: .*empty.glb: not a glTF file" "$C" "$T/empty.glb" -o "$T/keep.glb"
expect_fail "^hfc-charconv: .*missing.glb: no such file$" "$C" "$T/missing.glb" -o "$T/keep.glb"
assert_unchanged "$T/keep.glb"
assert_no_file "$T/never.glb"
expect_fail "^hfc-charconv: .*cycle.glb: node graph" "$C" "$S/cycle.glb" -o "$T/never.glb"
assert_no_file "$T/never.glb"
assert_no_temp "$T"

# Usage errors exit 2.
expect_fail "^hfc-charconv: .*x.obj: unknown character format" "$C" "$S/tiny.glb" -o "$T/x.obj"
"$C" "$S/tiny.glb" >/dev/null 2>&1
rc=$?
if [ $rc -eq 2 ]; then pass; else fail "no -o / --info: exit $rc, want 2"; fi
expect_fail "^hfc-charconv: nothing to do" "$C" "$S/tiny.glb"

finish
