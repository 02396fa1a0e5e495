#!/usr/bin/env bash
# hfc-calib extrinsics. Criterion 2 (rotation < 0.05 deg, centre < 1 mm, focal < 0.2%, RMS <
# 0.3 px against the ground truth after a rigid alignment, intrinsics perturbed by 1% in focal
# length and refined) on hfc-synth's board sequence ($HFC_STUDIO8, 8 cameras 512x512). The floor
# convention and the disconnected camera use the board sequence rendered by a unit test binary
# (test_extrinsics_render --render-board DIR). Also the floor convention and the bad inputs: one stderr line naming the camera or file,
# exit 1, no output written. Needs python3 (standard library).
. "$(dirname "$0")/lib.sh"
command -v python3 >/dev/null 2>&1 || { echo "no python3: skipped"; exit 77; }
S8=${HFC_STUDIO8:-}
[ -n "$S8" ] && [ -d "$S8/boards/chessboard/images" ] || { echo "no \$HFC_STUDIO8: skipped"; exit 77; }
CAL=$(tool hfc-calib)
GEN=$HFC_BIN/../tests/test_extrinsics_render
[ -x "$GEN" ] || { echo "no $GEN: skipped"; exit 77; }
S=$S8/boards/chessboard
B=$T/rb
"$GEN" --render-board "$B" || { echo "rendering failed"; exit 1; }

expect_ok "$CAL" extrinsics --help
assert_grep '^Example:' "$LAST_STDOUT"
assert_grep '^Usage:' "$LAST_STDOUT"
expect_fail '^hfc-calib extrinsics: .*required' "$CAL" extrinsics -o "$T/x" "$B"

# Per-camera intrinsics folders (DIR/camXX/cameras.txt) from the GT, perturbed; also an
# EasyMocap intri.yml copy for the YAML cases.
python3 - "$B/calib" "$T/intr" <<'PY' || fail "making intrinsics"
import os, sys
src, dst = sys.argv[1], sys.argv[2]
cams = {}
for line in open(os.path.join(src, "cameras.txt")):
    if line.startswith("#") or not line.strip(): continue
    f = line.split(); cams[f[0]] = f
names = {}
lines = [l for l in open(os.path.join(src, "images.txt")) if not l.startswith("#")]
for i in range(0, len(lines), 2):
    f = lines[i].split()
    if len(f) >= 10: names[f[9].split("/")[0]] = f[8]
for name, cid in sorted(names.items()):
    f = cams[cid]; model, w, h = f[1], f[2], f[3]; p = [float(x) for x in f[4:]]
    assert model == "PINHOLE", model
    fx, fy, cx, cy = p[0] * 1.01, p[1] * 0.99, p[2], p[3]
    os.makedirs(os.path.join(dst, name), exist_ok=True)
    with open(os.path.join(dst, name, "cameras.txt"), "w") as o:
        o.write("1 PINHOLE %s %s %.17g %.17g %.17g %.17g\n" % (w, h, fx, fy, cx, cy))
PY

# check.py OUT FRAME MODE: errors against the GT in the world of board FRAME (MODE board) or
# of the floor convention (MODE floor); prints them, fails past criterion 2's limits.
cat >"$T/check.py" <<'PY'
import json, math, os, sys
gt_dir, out, frame, mode, refine = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], sys.argv[5] == "1"
max_centre = float(sys.argv[6]) if len(sys.argv) > 6 else 1e-3
def qmat(q):
    w, x, y, z = q; n = math.sqrt(w*w + x*x + y*y + z*z); w, x, y, z = w/n, x/n, y/n, z/n
    return [[1-2*(y*y+z*z), 2*(x*y-w*z), 2*(x*z+w*y)], [2*(x*y+w*z), 1-2*(x*x+z*z), 2*(y*z-w*x)], [2*(x*z-w*y), 2*(y*z+w*x), 1-2*(x*x+y*y)]]
def mm(A, B): return [[sum(A[i][k]*B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
def mv(A, v): return [sum(A[i][k]*v[k] for k in range(3)) for i in range(3)]
def T(A): return [[A[j][i] for j in range(3)] for i in range(3)]
def read(d):
    cams = {}
    for l in open(os.path.join(d, "cameras.txt")):
        if l.startswith("#") or not l.strip(): continue
        f = l.split(); p = [float(x) for x in f[4:]]
        cams[f[0]] = [p[0]] + p if f[1] == "SIMPLE_PINHOLE" else p  # -> fx, fy, cx, cy
    poses = {}
    lines = [l for l in open(os.path.join(d, "images.txt")) if not l.startswith("#")]
    for i in range(0, len(lines), 2):
        f = lines[i].split()
        if len(f) < 10: continue
        name = f[9].split("/")[0]
        poses[name] = (qmat([float(x) for x in f[1:5]]), [float(x) for x in f[5:8]], cams[f[8]])
    return poses
gt, est = read(os.path.join(gt_dir, "calib")), read(out)
board = json.load(open(os.path.join(gt_dir, "gt", "board.json")))
fr = [x for x in board["frames"] if x["frame"] == frame][0]
RF = [fr["R"][0:3], fr["R"][3:6], fr["R"][6:9]]; tF = fr["t"]
if mode == "floor":  # x_board = S x_world + c0, c0 = corner 0
    s = board["square_size"]; c0 = mv(RF, [s, s, 0]); tF = [tF[k] + c0[k] for k in range(3)]
    RF = mm(RF, [[1, 0, 0], [0, -1, 0], [0, 0, -1]])
worst = [0, 0, 0]
for name in sorted(gt):
    Rg, tg, Kg = gt[name]; Re, te, Ke = est[name]
    R = mm(Rg, RF); t = [a + b for a, b in zip(mv(Rg, tF), tg)]  # GT in the chosen world
    M = mm(T(R), Re); ang = math.degrees(math.acos(max(-1, min(1, (M[0][0] + M[1][1] + M[2][2] - 1) / 2))))
    Cg = [-x for x in mv(T(R), t)]; Ce = [-x for x in mv(T(Re), te)]
    dc = math.dist(Cg, Ce)
    df = max(abs(Ke[0] / Kg[0] - 1), abs(Ke[1] / Kg[1] - 1))
    worst = [max(worst[0], ang), max(worst[1], dc), max(worst[2], df)]
print("worst rotation %.5f deg, centre %.4f mm, focal %.4f%%" % (worst[0], worst[1] * 1e3, worst[2] * 100))
ok = worst[0] < 0.05 and worst[1] < max_centre and (not refine or worst[2] < 0.002)
sys.exit(0 if ok else 1)
PY

rms_of() { sed -n 's/^RMS \([0-9.]*\) px.*/\1/p' "$1"; }
inlier_rms_of() { sed -n 's/^RMS .* inlier RMS \([0-9.]*\) px.*/\1/p' "$1"; }
# Criterion 2 on hfc-synth's own sequence ($S: 8 cameras 512x512, 64 frames of a 10 x 7
# chessboard of 10 cm squares: 32 between 60% and 130% of the way to the ring centre, seen by
# 2-5 cameras, 32 close and tilted, one camera each), world = board frame 1, errors after a
# rigid alignment to the GT rig (tests/cli/extr_rig_check.py). Measured on the fixture
# (hfc-synth --preset full --cameras 8 --frames 2, seed 1):
# - intrinsics refined from a start 1% off in fx and fy: rotation 0.0067 deg, centre 0.80 mm,
#   focal 0.024%, RMS 0.07 px over 128 views (seeds 2 and 3: 0.79 and 0.71 mm);
# - intrinsics fixed at the studio's (the GT): rotation 0.0058 deg, centre 0.28 mm;
# - 5% of the corners moved by 3-30 px (--detections, Huber loss): the level of the clean ones.
# A focal error the co-visible boards cannot tell from distance moves a camera along its axis,
# so the centre needs boards at a spread of depths (docs/calib.md, "Accuracy").
python3 - "$S/calib" "$T/intr8" <<'PY' || fail "making intrinsics"
import os, sys
src, dst = sys.argv[1], sys.argv[2]
cams = {}
for line in open(os.path.join(src, "cameras.txt")):
    if line.startswith("#") or not line.strip(): continue
    f = line.split(); cams[f[0]] = f
lines = [l for l in open(os.path.join(src, "images.txt")) if not l.startswith("#")]
for i in range(0, len(lines), 2):
    f = lines[i].split()
    if len(f) < 10: continue
    c = cams[f[8]]; p = [float(x) for x in c[4:]]
    os.makedirs(os.path.join(dst, f[9].split("/")[0]), exist_ok=True)
    with open(os.path.join(dst, f[9].split("/")[0], "cameras.txt"), "w") as o:
        o.write("1 PINHOLE %s %s %.17g %.17g %.17g %.17g\n" % (c[2], c[3], p[0] * 1.01, p[1] * 0.99, p[2], p[3]))
PY
CHECK=$(dirname "$0")/extr_rig_check.py
B8=(extrinsics --pattern chessboard --cols 9 --rows 6 --square 0.10 --world-board 1)
if expect_ok "$CAL" "${B8[@]}" --intrinsics "$T/intr8" --refine-intrinsics -o "$T/out" "$S"; then
  cat "$LAST_STDOUT"
  for f in cameras.txt images.txt points3D.txt intri.yml extri.yml residuals.csv; do
    assert_file "$T/out/$f"
  done
  assert_grep '^camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj$' "$T/out/residuals.csv"
  [ "$(grep -cE '^[0-9]+ [-0-9.e]+ .* [0-9]+ cam0[0-7]$' "$T/out/images.txt")" -eq 8 ] && pass ||
    fail "8 images named camXX"
  rms=$(rms_of "$LAST_STDOUT")
  assert_near "$rms" 0.15 0.15 "(chessboard RMS below 0.3 px)"
  if python3 "$CHECK" "$S" "$T/out" 1 1 0.05 1e-3 0.002; then pass; else fail "criterion 2 (refined)"; fi
  assert_no_temp "$T/out"
fi
if expect_ok "$CAL" "${B8[@]}" --intrinsics "$S/calib" -o "$T/outk" "$S"; then
  assert_near "$(rms_of "$LAST_STDOUT")" 0.15 0.15 "(RMS below 0.3 px, intrinsics fixed)"
  if python3 "$CHECK" "$S" "$T/outk" 1 0 0.05 1e-3 0.002; then pass; else fail "criterion 2 (fixed intrinsics)"; fi
fi

# Criterion 2 with 5% of the corners corrupted: the refined run's corners, every 20th-ish one
# (seeded) moved 3-30 px, read back with --detections.
if [ -f "$T/out/residuals.csv" ]; then
  python3 - "$T/out/residuals.csv" "$T/corrupt.csv" <<'PY' || fail "corrupting the corners"
import math, random, sys
random.seed(20261213)
rows = open(sys.argv[1]).read().splitlines(); out = [rows[0]]; bad = 0
for l in rows[1:]:
    f = l.split(",")
    if random.random() < 0.05:
        a = random.uniform(0, 2 * math.pi); r = random.uniform(3, 30); bad += 1
        f[3] = "%.6f" % min(511, max(1, float(f[3]) + r * math.cos(a)))
        f[4] = "%.6f" % min(511, max(1, float(f[4]) + r * math.sin(a)))
    out.append(",".join(f))
open(sys.argv[2], "w").write("\n".join(out) + "\n")
print("corrupted %d of %d corners" % (bad, len(rows) - 1))
assert 0.04 < bad / (len(rows) - 1) < 0.06
PY
  # The clean corners through --detections give the image run's result.
  if expect_ok "$CAL" "${B8[@]}" --intrinsics "$T/intr8" --refine-intrinsics \
      --detections "$T/out/residuals.csv" -o "$T/outd"; then
    assert_near "$(rms_of "$LAST_STDOUT")" "$rms" 1e-3 "(same RMS from --detections)"
    if python3 "$CHECK" "$S" "$T/outd" 1 1 0.05 1e-3 0.002; then pass; else fail "criterion 2 (--detections)"; fi
  fi
  if expect_ok "$CAL" "${B8[@]}" --intrinsics "$T/intr8" --refine-intrinsics --loss huber \
      --detections "$T/corrupt.csv" -o "$T/outc"; then
    cat "$LAST_STDOUT"
    assert_near "$(inlier_rms_of "$LAST_STDOUT")" 0.15 0.15 "(inlier RMS below 0.3 px, 5% corrupted)"
    if python3 "$CHECK" "$S" "$T/outc" 1 1 0.05 1e-3 0.002; then pass; else fail "criterion 2 (5% corrupted)"; fi
  fi
fi
# --detections: bad input names the file and the problem.
expect_fail "^hfc-calib extrinsics: --detections replaces BOARD_DIR" "$CAL" "${B8[@]}" \
  --intrinsics "$S/calib" --detections "$T/corrupt.csv" -o "$T/err" "$S"
expect_fail "^hfc-calib extrinsics: $T/nothere.csv: no such file" "$CAL" "${B8[@]}" \
  --intrinsics "$S/calib" --detections "$T/nothere.csv" -o "$T/err"
printf 'camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\ncam00,1,3,10,10,0,0\ncam00,1,3,11,10,0,0\n' >"$T/dup.csv"
expect_fail "^hfc-calib extrinsics: $T/dup.csv: cam00 frame 1: corner 3 twice" "$CAL" "${B8[@]}" \
  --intrinsics "$S/calib" --detections "$T/dup.csv" -o "$T/err"
printf 'camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\ncam00,1,54,10,10,0,0\n' >"$T/off.csv"
expect_fail "^hfc-calib extrinsics: $T/off.csv: cam00 frame 1: corner 54 is not on the board \(0..53\)" \
  "$CAL" "${B8[@]}" --intrinsics "$S/calib" --detections "$T/off.csv" -o "$T/err"
printf 'camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\ncam00,1,5,600,10,0,0\n' >"$T/out.csv"
expect_fail "^hfc-calib extrinsics: $T/out.csv: cam00 frame 1: corner 5 at \(600, 10\) is outside the 512x512 image" \
  "$CAL" "${B8[@]}" --intrinsics "$S/calib" --detections "$T/out.csv" -o "$T/err"
printf 'camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj\ncam00,1,5,nan,10,0,0\n' >"$T/nan.csv"
expect_fail "^hfc-calib extrinsics: $T/nan.csv:2: " \
  "$CAL" "${B8[@]}" --intrinsics "$S/calib" --detections "$T/nan.csv" -o "$T/err"
assert_no_file "$T/err"

# Floor convention: world from board frame 3 as if it lay on the floor.
if expect_ok "$CAL" extrinsics --pattern chessboard --cols 9 --rows 6 --square 0.10 \
    --intrinsics "$B/calib" --floor 3 -o "$T/outf" "$B"; then
  if python3 "$T/check.py" "$B" "$T/outf" 3 floor 0 3e-3; then pass; else fail "floor world frame"; fi
fi

# ---- bad input (criterion 6) ----
# A board folder of symlinks whose images can be replaced one by one.
mkboard() {
  rm -rf "$1"; mkdir -p "$1/images"
  for d in "$2"/images/cam*; do mkdir "$1/images/$(basename "$d")"; ln -s "$d"/*.png "$1/images/$(basename "$d")/"; done
}
python3 - "$T/blank.png" <<'PY'
import struct, sys, zlib
w = h = 512
raw = b"".join(b"\0" + b"\x80" * (3 * w) for _ in range(h))
def chunk(t, d): return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
open(sys.argv[1], "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
PY
blank() { rm -f "$1"; cp "$T/blank.png" "$1"; }
ARGS=(extrinsics --pattern chessboard --cols 9 --rows 6 --square 0.10)
ARGS8=(extrinsics --pattern chessboard --cols 9 --rows 6 --square 0.10)

# cam07 keeps only frame 7 (which it sees), which the others no longer see.
mkboard "$T/dis" "$B"
for f in "$T"/dis/images/cam07/*.png; do [ "$(basename "$f")" = 000007.png ] || blank "$f"; done
for d in "$T"/dis/images/cam0[0-6]; do blank "$d/000007.png"; done
expect_fail '^hfc-calib extrinsics: cam07: never sees the board in the same frame as cam00, cam01, cam02, cam03, ' \
  "$CAL" "${ARGS[@]}" --intrinsics "$B/calib" -o "$T/err" "$T/dis"
assert_no_file "$T/err"

# Missing intrinsics of one camera (per-camera folders): the message names the file.
cp -r "$T/intr" "$T/intr2"; rm -rf "$T/intr2/cam03"
expect_fail "^hfc-calib extrinsics: $T/intr2/cam03/intri.yml: no such file" \
  "$CAL" "${ARGS[@]}" --intrinsics "$T/intr2" -o "$T/err" "$B"
assert_no_file "$T/err"
expect_fail "^hfc-calib extrinsics: $T/nowhere: no such folder" \
  "$CAL" "${ARGS[@]}" --intrinsics "$T/nowhere" -o "$T/err" "$B"
assert_no_file "$T/err"

# intri.yml missing a key: the message names the file and the key; an existing output stays.
mkdir -p "$T/yml"
python3 - "$S/calib/intri.yml" "$T/yml/intri.yml" <<'PY'
import sys
lines = open(sys.argv[1]).read().split("\n"); out = []; skip = False
for l in lines:
    if l.startswith("dist_cam03"): skip = True; continue
    if skip and (l.startswith(" ") or l.startswith("\t")): continue
    skip = False; out.append(l)
open(sys.argv[2], "w").write("\n".join(out))
PY
cp -r "$T/out" "$T/keep" 2>/dev/null && snapshot "$T/keep/images.txt"
expect_fail "^hfc-calib extrinsics: $T/yml/intri.yml: .*dist_cam03" "$CAL" "${ARGS8[@]}" --intrinsics "$T/yml" -o "$T/keep" "$S"
[ -f "$T/keep/images.txt.sha256.$$" ] && assert_unchanged "$T/keep/images.txt"

# No board in any image.
mkboard "$T/none" "$S"
for f in "$T"/none/images/cam*/*.png; do blank "$f"; done
expect_fail "^hfc-calib extrinsics: $T/none/images: no board found in any image" "$CAL" "${ARGS8[@]}" --intrinsics "$S/calib" -o "$T/err" "$T/none"
assert_no_file "$T/err"

# A non-image file among the images.
mkboard "$T/bad" "$S"
rm -f "$T/bad/images/cam02/000004.png"; echo "not a picture" >"$T/bad/images/cam02/000004.png"
expect_fail "^hfc-calib extrinsics: $T/bad/images/cam02/000004.png: " "$CAL" "${ARGS8[@]}" --intrinsics "$S/calib" -o "$T/err" "$T/bad"
assert_no_file "$T/err"

finish
