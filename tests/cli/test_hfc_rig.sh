#!/usr/bin/env bash
# hfc-rig: rigging a glTF asset and the MakeHuman body; synthetic meshes for the bad-input
# cases of issue 6 criterion 5 (non-manifold, several components, joints outside the mesh,
# label file of the wrong length) and missing / corrupt files.
. "$(dirname "$0")/lib.sh"
RIG=$(tool hfc-rig)
CONV=$(tool hfc-charconv)

# cube OFFSET SIZE FIRST: an OBJ cube (6 quads) centred at x = OFFSET; FIRST = index of its
# first vertex (1-based).
cube() {
  local o=$1 s=$2 b=$3
  for z in -1 1; do for y in -1 1; do for x in -1 1; do
    echo "v $(echo "$o + $x * $s" | bc -l) $(echo "$y * $s" | bc -l) $(echo "$z * $s" | bc -l)"
  done; done; done
  # vertex (x, y, z) in {0,1}^3 -> b + x + 2y + 4z
  echo "f $((b + 0)) $((b + 2)) $((b + 3)) $((b + 1))"
  echo "f $((b + 4)) $((b + 5)) $((b + 7)) $((b + 6))"
  echo "f $((b + 0)) $((b + 1)) $((b + 5)) $((b + 4))"
  echo "f $((b + 2)) $((b + 6)) $((b + 7)) $((b + 3))"
  echo "f $((b + 0)) $((b + 4)) $((b + 6)) $((b + 2))"
  echo "f $((b + 1)) $((b + 3)) $((b + 7)) $((b + 5))"
}
cube 0 1 1 >"$T/cube.obj"
{ cube 0 1 1; cube 5 0.3 9; } >"$T/two.obj"
cat >"$T/skel.json" <<'JSON'
{"format": "hifecap-skeleton", "version": 1, "name": "stick",
 "joints": [{"name": "root", "parent": null, "head": [0, -0.6, 0], "dofs": []},
            {"name": "mid", "parent": "root", "head": [0, 0, 0], "dofs": [{"axis": "x", "lo": -90, "hi": 90}]},
            {"name": "tip", "parent": "mid", "head": [0, 0.6, 0], "dofs": [{"axis": "z"}]}]}
JSON

# 1. A synthetic cube with a JSON skeleton.
expect_ok "$RIG" "$T/cube.obj" --skeleton "$T/skel.json" -o "$T/cube.glb"
expect_ok "$CONV" "$T/cube.glb" --info
grep -q "^joints: 3" "$LAST_STDOUT" && pass || fail "cube: 3 joints"
grep -q "^influences: 3" "$LAST_STDOUT" && pass || fail "cube: 3 influences"

# 2. Several components: the largest is kept with a warning.
expect_ok "$RIG" "$T/two.obj" --skeleton "$T/skel.json" -o "$T/two.glb"
grep -q "2 components: keeping the largest (8 of 16" "$LAST_STDERR" && pass || fail "components warning: $(cat "$LAST_STDERR")"
expect_ok "$CONV" "$T/two.glb" --info
grep -q "^vertices: 8" "$LAST_STDOUT" && pass || fail "two: 8 vertices kept"

# 3. Joints outside the mesh: projected inside with a warning.
echo '{"format": "hifecap-joints", "joints": {"tip": [0, 3, 0]}}' >"$T/joints.json"
expect_ok "$RIG" "$T/cube.obj" --skeleton "$T/skel.json" --joints "$T/joints.json" \
  --save-skeleton "$T/fitted.json" -o "$T/out.glb"
grep -q "joint 'tip' lies outside the mesh" "$LAST_STDERR" && pass || fail "outside warning: $(cat "$LAST_STDERR")"
python3 - "$T/fitted.json" <<'PY' && pass || fail "fitted tip inside the cube"
import json, sys
j = {x["name"]: x for x in json.load(open(sys.argv[1]))["joints"]}
y = j["tip"]["head"][1]
sys.exit(0 if -1 < y < 1 else 1)
PY

# 4. Non-manifold: three faces on one edge.
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n' >"$T/nm.obj"
expect_fail "hfc-rig: .*nm.obj: not a manifold: 1 edges are shared by more than two faces" \
  "$RIG" "$T/nm.obj" --skeleton "$T/skel.json" -o "$T/nm.glb"
[ ! -e "$T/nm.glb" ] && pass || fail "nothing written for a non-manifold mesh"

# 5. Label file of the wrong length (the cube has 8 vertices).
printf 'skin\nskin\nskin\n' >"$T/labels.txt"
expect_fail "hfc-rig: .*labels.txt: 3 labels, but the mesh has 8 vertices" \
  "$RIG" "$T/cube.obj" --skeleton "$T/skel.json" --labels "$T/labels.txt" -o "$T/l.glb"
[ ! -e "$T/l.glb" ] && pass || fail "nothing written for a bad label file"
for i in 1 2 3 4 5 6 7 8; do echo shirt; done >"$T/labels8.txt"
expect_ok "$RIG" "$T/cube.obj" --skeleton "$T/skel.json" --labels "$T/labels8.txt" -o "$T/l8.glb"
expect_ok "$CONV" "$T/l8.glb" --info
grep -q "rigidity" "$LAST_STDOUT" && pass || fail "rigidity stored"

# 6. Missing and corrupt inputs; an existing output is left untouched.
echo keep >"$T/keep.glb"
expect_fail "hfc-rig: .*nope.obj" "$RIG" "$T/nope.obj" --skeleton "$T/skel.json" -o "$T/keep.glb"
printf 'v 0 0\nf 1 2 x\n' >"$T/bad.obj"
expect_fail "hfc-rig: .*bad.obj" "$RIG" "$T/bad.obj" --skeleton "$T/skel.json" -o "$T/keep.glb"
head -c 100 /dev/urandom >"$T/bad.glb"
expect_fail "hfc-rig: .*bad.glb" "$RIG" "$T/bad.glb" -o "$T/keep.glb"
echo '{"joints": [{"name": "a", "parent": "b"}]}' >"$T/badskel.json"
expect_fail "hfc-rig: .*badskel.json: joint 0 \('a'\): parent 'b' is not an earlier joint" \
  "$RIG" "$T/cube.obj" --skeleton "$T/badskel.json" -o "$T/keep.glb"
expect_fail "hfc-rig: .*: not valid JSON|truncated JSON" \
  "$RIG" "$T/cube.obj" --skeleton "$T/skel.json" --joints "$T/bad.obj" -o "$T/keep.glb"
expect_fail "hfc-rig: nosuch: no such file" \
  "$RIG" "$T/cube.obj" --skeleton nosuch -o "$T/keep.glb"
[ "$(cat "$T/keep.glb")" = keep ] && pass || fail "existing output changed"
expect_fail "hfc-rig: no output" "$RIG" "$T/cube.obj"

# 7. Real assets: CesiumMan (own skeleton), the MakeHuman body (cmu_mb template).
if [ -n "${HFC_DATA_DIR:-}" ] && [ -d "$HFC_DATA_DIR/khronos_gltf_rigged" ]; then
  expect_ok "$RIG" "$HFC_DATA_DIR/khronos_gltf_rigged/CesiumMan.glb" -o "$T/cesium.glb" \
    --preview "$T/cesium.png"
  expect_ok "$CONV" "$T/cesium.glb" --info
  grep -q "^vertices: 3273" "$LAST_STDOUT" && pass || fail "cesium vertices"
  grep -q "^joints: 19" "$LAST_STDOUT" && pass || fail "cesium joints"
  grep -q "^influences: 4" "$LAST_STDOUT" && pass || fail "cesium influences"
  [ -s "$T/cesium.png" ] && pass || fail "preview written"
  expect_ok "$RIG" "$HFC_DATA_DIR/makehuman/mesh/base.obj" --scale 0.1 --skeleton cmu_mb \
    --makehuman "$HFC_DATA_DIR/makehuman" -o "$T/mh.glb"
  grep -q "154 components: keeping the largest (13380 of 19158" "$LAST_STDERR" && pass || fail "mh components"
  expect_ok "$CONV" "$T/mh.glb" --info
  grep -q "^vertices: 13380" "$LAST_STDOUT" && pass || fail "mh vertices"
  grep -q "^landmarks: 27" "$LAST_STDOUT" && pass || fail "mh landmarks"
  # Against the artist weights over 20 frames of two clips (a smoke check; criterion 1 itself,
  # 200 frames of every clip, is asserted by test_rig_artist and reported by bench/rig.sh).
  expect_ok "$CONV" "$HFC_DATA_DIR/makehuman" --rig cmu_mb --no-expressions -o "$T/artist.glb"
  expect_ok "$(tool hfc-skindiff)" "$T/artist.glb" "$T/mh.glb" --frames 20 \
    "$HFC_DATA_DIR/cmu_mocap/cmu_12_03_walk.bvh" "$HFC_DATA_DIR/cmu_mocap/cmu_14_14_jumping_jacks_subset_30fps.bvh"
  python3 - "$LAST_STDOUT" <<'PY' && pass || fail "skindiff: $(cat "$LAST_STDOUT")"
import sys
kv = dict(x.split("=") for x in open(sys.argv[1]).read().split())
sys.exit(0 if float(kv["dqs_mean"]) < 0.02 and float(kv["dqs_p95"]) < 0.05 else 1)
PY
fi
finish
