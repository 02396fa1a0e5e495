#!/usr/bin/env bash
# CLI test of hfc-meshconv: conversions with value checks, and hostile meshes.
. "$(dirname "$0")/lib.sh"
M=$(tool hfc-meshconv)
check_tool_contract hfc-meshconv

# A unit square as two triangles, with colours.
cat >"$T/sq.ply" <<'PLY'
ply
format ascii 1.0
comment a unit square
element vertex 4
property float x
property float y
property float z
property uchar red
property uchar green
property uchar blue
element face 2
property list uchar int vertex_indices
end_header
0 0 0 255 0 0
1 0 0 0 255 0
1 1 0 0 0 255
0 1 0.5 10 20 30
3 0 1 2
3 0 2 3
PLY
expect_ok "$M" "$T/sq.ply" -o "$T/sq.obj"
assert_grep '^v 0 1 0.5' "$T/sq.obj"
assert_grep '^f 1 3 4' "$T/sq.obj"
expect_ok "$M" "$T/sq.obj" -o "$T/back.ply" --ascii
assert_grep '^element vertex 4$' "$T/back.ply"
assert_grep '^element face 2$' "$T/back.ply"
expect_ok "$M" "$T/sq.ply" -o "$T/sq-bin.ply"
# Binary little endian: header + 4 * (3 floats + 3 uchar) + 2 * (1 + 3 * 4) bytes.
hdr=$(grep -abo 'end_header' "$T/sq-bin.ply" | cut -d: -f1)
size=$(stat -c %s "$T/sq-bin.ply")
assert_near "$size" $((hdr + 11 + 4 * 15 + 2 * 13)) 0 "(binary PLY size)"

# A quad with groups, triangulated and one group extracted.
cat >"$T/g.obj" <<'OBJ'
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 5 5 5
v 6 5 5
v 6 6 5
g body
f 1 2 3 4
g hair
f 5 6 7
OBJ
expect_ok "$M" --group body --triangulate "$T/g.obj" -o "$T/body.obj"
n_v=$(grep -c '^v ' "$T/body.obj")
n_f=$(grep -c '^f ' "$T/body.obj")
assert_near "$n_v" 4 0 "(body vertices)"
assert_near "$n_f" 2 0 "(body triangles)"

# Hostile input: each fails with one line naming the file, no output, old output untouched.
printf 'ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n\001\002\003' >"$T/lying.ply"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 123\n' >"$T/range.obj"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n' >"$T/zero.obj"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 nan 0\n' >"$T/nan.ply"
printf 'ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n' >"$T/noend.ply"
head -c 60 "$T/sq-bin.ply" >"$T/trunc.ply"
: >"$T/empty.obj"
cp "$T/sq.obj" "$T/keep.obj"
snapshot "$T/keep.obj"
expect_fail "^hfc-meshconv: .*lying\.ply: .*truncated" "$M" "$T/lying.ply" -o "$T/keep.obj"
expect_fail "^hfc-meshconv: .*range\.obj:4: .*out of range" "$M" "$T/range.obj" -o "$T/keep.obj"
expect_fail "^hfc-meshconv: .*zero\.obj:4: .*" "$M" "$T/zero.obj" -o "$T/keep.obj"
expect_fail "^hfc-meshconv: .*nan\.ply.*" "$M" "$T/nan.ply" -o "$T/keep.obj"
expect_fail "^hfc-meshconv: .*noend\.ply.*end_header" "$M" "$T/noend.ply" -o "$T/keep.obj"
expect_fail "^hfc-meshconv: .*trunc\.ply.*" "$M" "$T/trunc.ply" -o "$T/keep.obj"
expect_fail "^hfc-meshconv: .*missing\.ply" "$M" "$T/missing.ply" -o "$T/keep.obj"
expect_fail "^hfc-meshconv: .*no group" "$M" --group nope "$T/g.obj" -o "$T/keep.obj"
expect_fail "^hfc-meshconv: .*keep\.stl: unknown mesh format" "$M" "$T/sq.ply" -o "$T/keep.stl"
assert_unchanged "$T/keep.obj"
expect_fail "^hfc-meshconv: .*no/such/dir/x\.ply: cannot create output" "$M" "$T/sq.ply" -o "$T/no/such/dir/x.ply"
mkdir -p "$T/ro" && chmod 555 "$T/ro"
expect_fail "^hfc-meshconv: .*ro/x\.ply: cannot create output: Permission denied" run_as_nobody "$M" "$T/sq.ply" -o "$T/ro/x.ply"
assert_no_file "$T/ro/x.ply"
assert_no_temp "$T"

# Real data: the MakeHuman body group has 13,380 vertices.
if [ -n "${HFC_DATA_DIR:-}" ] && [ -f "$HFC_DATA_DIR/makehuman/mesh/base.obj" ]; then
  expect_ok "$M" --group body "$HFC_DATA_DIR/makehuman/mesh/base.obj" -o "$T/mh.ply"
  assert_grep '^element vertex 13380$' "$T/mh.ply"
fi
finish
