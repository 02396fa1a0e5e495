#!/usr/bin/env bash
# hfc-calib colmap: import/export, the one-camera-per-folder check, bad inputs of sfm and
# triangulate, and how a failing or missing colmap program is reported (a stand-in program
# through $HFC_COLMAP, so this test needs no COLMAP).
. "$(dirname "$0")/lib.sh"
export LC_ALL=C
C=$(tool hfc-calib)
SRC="$HFC_SOURCE_DIR/tests/cli/data/colmap_rig"

for sub in sfm triangulate import export; do
  expect_ok "$C" colmap "$sub" --help
  assert_grep '^Example:' "$LAST_STDOUT"
done
expect_ok "$C" colmap --help
expect_fail "^hfc-calib colmap: unknown subcommand 'nope'" "$C" colmap nope
"$C" colmap sfm --images "$T" >/dev/null 2>&1
rc=$?; if [ $rc -eq 2 ]; then pass; else fail "missing -o: exit $rc, want 2"; fi
expect_fail 'exclude each other$' "$C" colmap sfm --images "$T" -o "$T/x" --single-camera --camera-per-folder

# ---- import / export ----
expect_ok "$C" colmap import -q "$SRC" -o "$T/txt0"
expect_ok "$C" colmap export -q "$T/txt0" -o "$T/bin"
for f in cameras images points3D; do assert_file "$T/bin/$f.bin"; done
expect_ok "$C" colmap import -q "$T/bin" -o "$T/txt" --camera-per-folder
for f in cameras images points3D; do
  # %.17g text and binary hold the same doubles: text -> binary -> text is the same text.
  if cmp -s "$T/txt0/$f.txt" "$T/txt/$f.txt"; then pass; else fail "$f.txt changed through binary"; fi
done
# The test model of hfc-camconv (text and binary, 2D and 3D points) survives both ways.
expect_ok "$C" colmap export -q "$HFC_SOURCE_DIR/tests/cli/data/colmap_model" -o "$T/mbin"
expect_ok "$C" colmap import -q "$T/mbin" -o "$T/mtxt"
expect_ok "$C" colmap export -q "$T/mtxt" -o "$T/mbin2"
for f in cameras images points3D; do
  if cmp -s "$T/mbin/$f.bin" "$T/mbin2/$f.bin"; then pass; else fail "$f.bin differs after text"; fi
done

# One camera for all images when one per folder is asked: refused, naming the images.
rm -rf "$T/one"; cp -r "$SRC" "$T/one"
awk '!/^#/ && NF == 10 { $9 = 1 } 1' "$SRC/images.txt" >"$T/one/images.txt"
expect_ok "$C" colmap import -q "$T/one" -o "$T/one_ok"     # allowed unless asked
expect_fail '^hfc-calib colmap import: .*/one: images cam00/000000.png and cam01/000000.png are in different camera folders but share camera 1' \
  "$C" colmap import "$T/one" -o "$T/one_out" --camera-per-folder
assert_no_file "$T/one_out"
expect_fail '/nope: no such folder$' "$C" colmap import "$T/nope" -o "$T/o"
rm -rf "$T/inc"; cp -r "$SRC" "$T/inc"; rm "$T/inc/images.txt"
expect_fail 'incomplete COLMAP model: no images.txt$' "$C" colmap export "$T/inc" -o "$T/o"
assert_no_file "$T/o"

# ---- sfm: bad image folders (checked before COLMAP runs; nothing is written) ----
mkdir -p "$T/photos" "$T/mixed/cam00"
if [ -n "${HFC_DATA_DIR:-}" ] && [ -d "$HFC_DATA_DIR/opensfm_lund/images" ]; then
  cp "$HFC_DATA_DIR/opensfm_lund/images/01.jpg" "$HFC_DATA_DIR/opensfm_lund/images/02.jpg" "$T/photos/"
else
  "$(tool hfc-synth)" --help >/dev/null 2>&1  # no photos: make two tiny images with oiiotool
  oiiotool --create 32x32 3 -o "$T/photos/01.jpg" >/dev/null 2>&1
  cp "$T/photos/01.jpg" "$T/photos/02.jpg"
fi
echo "shot list" >"$T/photos/notes.txt"
expect_fail '^hfc-calib colmap sfm: .*photos/notes.txt: ' "$C" colmap sfm --images "$T/photos" -o "$T/sfm_out"
assert_no_file "$T/sfm_out"
rm "$T/photos/notes.txt"
printf 'not a jpeg' >"$T/photos/03.jpg"
expect_fail 'photos/03.jpg: not a JPEG file$' "$C" colmap sfm --images "$T/photos" -o "$T/sfm_out"
assert_no_file "$T/sfm_out"
rm "$T/photos/03.jpg"
cp "$T/photos/01.jpg" "$T/mixed/cam00/"; cp "$T/photos/01.jpg" "$T/mixed/"
expect_fail '/mixed: holds both image files and folders' "$C" colmap sfm --images "$T/mixed" -o "$T/sfm_out"
expect_fail '/nope: no such folder$' "$C" colmap sfm --images "$T/nope" -o "$T/sfm_out"
mkdir -p "$T/none"
expect_fail '/none: no images$' "$C" colmap sfm --images "$T/none" -o "$T/sfm_out"
assert_no_file "$T/sfm_out"

# ---- how COLMAP failures read: a stand-in program, run without a shell ----
cat >"$T/fake-colmap" <<'SH'
#!/bin/sh
echo "Processing..."
echo "ERROR: the stand-in refuses $1" >&2
echo "trailing noise"
exit 3
SH
chmod +x "$T/fake-colmap"
HFC_COLMAP="$T/fake-colmap" expect_fail '^hfc-calib colmap sfm: colmap feature_extractor failed \(exit 3\): ERROR: the stand-in refuses feature_extractor \(log: .*/work/colmap.log\)$' \
  "$C" colmap sfm --images "$T/photos" -o "$T/sfm_out" --work "$T/work"
assert_grep '^\$ .*fake-colmap feature_extractor --database_path ' "$T/work/colmap.log"
assert_grep '--SiftExtraction.use_gpu 0' "$T/work/colmap.log"
assert_grep '--ImageReader.single_camera 1' "$T/work/colmap.log"   # a flat folder: one camera
assert_no_file "$T/sfm_out"
HFC_COLMAP="$T/no-such-colmap" expect_fail 'no-such-colmap: cannot run COLMAP \(No such file or directory\); install colmap or set HFC_COLMAP$' \
  "$C" colmap sfm --images "$T/photos" -o "$T/sfm_out2" --work "$T/work2"
# A folder per camera asks COLMAP for one camera per folder.
mkdir -p "$T/rig/cam00" "$T/rig/cam01"
cp "$T/photos/01.jpg" "$T/rig/cam00/000000.jpg"; cp "$T/photos/02.jpg" "$T/rig/cam01/000000.jpg"
HFC_COLMAP="$T/fake-colmap" expect_fail 'feature_extractor failed' "$C" colmap sfm --images "$T/rig" -o "$T/rig_out" --work "$T/work3"
assert_grep '--ImageReader.single_camera_per_folder 1' "$T/work3/colmap.log"
assert_grep '^cam01/000000.jpg$' "$T/work3/image_list.txt"

# ---- triangulate: bad studios ----
expect_fail '/nostudio/calib' "$C" colmap triangulate --studio "$T/nostudio" -o "$T/tri"
mkdir -p "$T/st/calib"; cp "$SRC"/*.txt "$T/st/calib/"
expect_fail '/st/images/cam00/000000.png: no such file$' "$C" colmap triangulate --studio "$T/st" -o "$T/tri"
assert_no_file "$T/tri"
finish
