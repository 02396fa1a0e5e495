#!/usr/bin/env bash
# hfc-calib convert: COLMAP <-> EasyMocap YAML <-> nerfstudio transforms.json; the lossless
# chain COLMAP -> YAML -> transforms.json -> COLMAP (issue 4, criterion 5); bad inputs.
. "$(dirname "$0")/lib.sh"
export LC_ALL=C
C=$(tool hfc-calib)
SRC="$HFC_SOURCE_DIR/tests/cli/data/colmap_rig"

expect_ok "$C" convert --help
assert_grep '^Example:' "$LAST_STDOUT"
expect_fail '^hfc-calib convert: -o is required$' "$C" convert "$SRC"

# canon MODEL_DIR: one line per image, keyed by the camera folder (or the name's stem):
# key model params... qw qx qy qz tx ty tz, quaternion normalised with qw >= 0.
canon() {
  awk 'FNR == 1 { f++ } /^#/ { next }
    f == 1 && NF >= 5 { m = $2; for (i = 3; i <= NF; i++) m = m " " $i; cam[$1] = m; next }
    f == 2 && NF == 10 { key = $10; sub(/\/.*/, "", key); sub(/\.[^.]*$/, "", key)
      s = sqrt($2 * $2 + $3 * $3 + $4 * $4 + $5 * $5); if ($2 < 0) s = -s
      printf "%s %s %.17g %.17g %.17g %.17g %s %s %s\n", key, cam[$9], $2 / s, $3 / s, $4 / s, $5 / s, $6, $7, $8 }' \
    "$1/cameras.txt" "$1/images.txt" | sort
}
# same_canon A B TOL: same keys and models, every number within TOL (relative above 1).
same_canon() {
  canon "$1" >"$T/ca"
  canon "$2" >"$T/cb"
  if paste -d'|' "$T/ca" "$T/cb" | awk -F'|' -v tol="$3" '{
      na = split($1, a, " "); nb = split($2, b, " ")
      if (na != nb || a[1] != b[1] || a[2] != b[2]) { print "differs: " $0; bad = 1; next }
      for (i = 3; i <= na; i++) { d = a[i] - b[i]; if (d < 0) d = -d; s = a[i] < 0 ? -a[i] : a[i]
        if (s < 1) s = 1; if (d > tol * s) { print "field " i ": " a[i] " vs " b[i]; bad = 1 }
        if (d > worst) worst = d }
    } END { printf "max difference %.3g\n", worst > "/dev/stderr"; exit bad }' \
    && [ "$(wc -l <"$T/ca")" -eq "$(wc -l <"$T/cb")" ] && [ -s "$T/ca" ]; then
    pass
  else
    fail "$1 and $2 differ beyond $3"
  fi
}

# ---- criterion 5: COLMAP -> YAML -> transforms.json -> COLMAP ----
expect_ok "$C" convert -q --names folder "$SRC" -o "$T/yml"
assert_file "$T/yml/intri.yml"
assert_grep '^R_cam01: !!opencv-matrix' "$T/yml/extri.yml"
assert_grep '^Rot_cam01: !!opencv-matrix' "$T/yml/extri.yml"
# OpenCV's principal point is COLMAP's minus 0.5: 342.78315473308373 - 0.5.
assert_grep '3\.4228315473308373e\+02' "$T/yml/intri.yml"
expect_ok "$C" convert -q --image-ext .png "$T/yml" -o "$T/nerf/transforms.json"
J="$T/nerf/transforms.json"
assert_file "$J"
assert_grep '"camera_model": "OPENCV"' "$J"
assert_grep '"file_path": "images/cam02.png"' "$J"
# transforms.json keeps COLMAP's principal point (no shift) and writes %.17g.
assert_grep '"cx": 342.78315473308373,' "$J"
assert_grep '"w": 1920,' "$J"
expect_ok "$C" convert -q "$T/nerf" -o "$T/back" --to colmap
assert_file "$T/back/cameras.txt"
same_canon "$SRC" "$T/back" 1e-9
# Each camera kept its model (the smallest exact one, as the fixture chose).
assert_grep ' FULL_OPENCV 1024 768 ' "$T/back/cameras.txt"
assert_grep ' SIMPLE_RADIAL 800 600 612.34567890123458 ' "$T/back/cameras.txt"
# Direct COLMAP -> transforms.json -> COLMAP (binary) -> text: exact to 1e-12.
expect_ok "$C" convert -q "$SRC" -o "$T/d.json"
expect_ok "$C" convert -q "$T/d.json" -o "$T/dbin" --to colmap -t bin
assert_file "$T/dbin/images.bin"
expect_ok "$C" convert -q "$T/dbin" -o "$T/dtxt" --to colmap
same_canon "$SRC" "$T/dtxt" 1e-12
# The camera centre is the translation column of transform_matrix: image 3 (q = 0.5 * (1, 1,
# -1, 1), t = (1.25, -0.5, 2.75)) has C = -R^T t = (-2.75, 1.25, -0.5).
awk '/"file_path": "images\/cam02\/000000.png"/ { on = 1 } on && /^        \[/ { gsub(/[\[\],]/, ""); print $4; n++; if (n == 3) exit }' "$T/d.json" >"$T/c3"
assert_near "$(sed -n 1p "$T/c3")" -2.75 1e-12 cx
assert_near "$(sed -n 2p "$T/c3")" 1.25 1e-12 cy
assert_near "$(sed -n 3p "$T/c3")" -0.5 1e-12 cz

# ---- bad inputs: one stderr line naming the file, exit 1, nothing written ----
rm -rf "$T/badyml"; cp -r "$T/yml" "$T/badyml"
# YAML missing a key: drop dist_cam02 (the key line and the matrix lines after it).
awk '/^dist_cam02:/ { skip = 1; next } skip && /^[A-Za-z]/ { skip = 0 } !skip' "$T/yml/intri.yml" >"$T/badyml/intri.yml"
expect_fail '^hfc-calib convert: .*badyml/intri.yml: .*cam02.*dist_cam02' "$C" convert "$T/badyml" -o "$T/o1"
assert_no_file "$T/o1"
# extri.yml missing T_: names the file and the camera.
cp "$T/yml/intri.yml" "$T/badyml/intri.yml"
awk '/^T_cam01:/ { skip = 1; next } skip && /^[A-Za-z]/ { skip = 0 } !skip' "$T/yml/extri.yml" >"$T/badyml/extri.yml"
expect_fail 'badyml/extri.yml: .*T_cam01' "$C" convert "$T/badyml" -o "$T/o1"
assert_no_file "$T/o1"
# transforms.json missing fl_x in one frame.
mkdir -p "$T/badnerf"
awk '/"fl_x"/ && !done { done = 1; next } 1' "$J" >"$T/badnerf/transforms.json"
expect_fail '^hfc-calib convert: .*badnerf/transforms.json: frame 0: no key "fl_x"$' "$C" convert "$T/badnerf" -o "$T/o2"
assert_no_file "$T/o2"
printf '{"frames": [' >"$T/trunc.json"
expect_fail 'trunc.json: not valid JSON$' "$C" convert "$T/trunc.json" -o "$T/o2"
expect_fail ': no such file or folder$' "$C" convert "$T/nope" -o "$T/o2"
mkdir -p "$T/empty"
expect_fail '/empty: neither a COLMAP model' "$C" convert "$T/empty" -o "$T/o2"
assert_no_file "$T/o2"
# An existing output survives a failed run.
mkdir -p "$T/keep"; cp "$T/yml/intri.yml" "$T/keep/"
snapshot "$T/keep/intri.yml"
expect_fail 'badnerf/transforms.json' "$C" convert "$T/badnerf" -o "$T/keep" --to yaml
assert_unchanged "$T/keep/intri.yml"
assert_no_temp "$T"

# hfc-camconv (the COLMAP <-> YAML subset) still agrees with convert.
expect_ok "$(tool hfc-camconv)" -q --names folder "$SRC" "$T/yml_camconv"
if cmp -s "$T/yml/intri.yml" "$T/yml_camconv/intri.yml" && cmp -s "$T/yml/extri.yml" "$T/yml_camconv/extri.yml"; then pass; else fail "hfc-camconv and convert disagree"; fi
finish
