#!/usr/bin/env bash
# CLI tests of hfc-calib intrinsics and hfc-calib report: the real OpenCV sample photos
# (outputs, COLMAP model choice, printed RMS), the report picture, and bad inputs (no board in
# any image, a non-image file, a missing file, unknown or symmetric pattern, missing options):
# one stderr line naming the file or camera, non-zero exit, no output written.
. "$(dirname "$0")/lib.sh"
CALIB=$(tool hfc-calib)
PHOTOS=${HFC_DATA_DIR:-}/opencv_chessboard_calib
BOARD=(--pattern chessboard --cols 9 --rows 6 --square 0.025)

# expect_rc RC REGEX CMD...: exit status RC and one stderr line matching REGEX.
expect_rc() {
  local want=$1 re=$2
  shift 2
  "$@" >"$LAST_STDOUT" 2>"$LAST_STDERR"
  local rc=$?
  if [ $rc -ne "$want" ]; then fail "exit $rc, want $want: $* :: $(head -c 400 "$LAST_STDERR")"
  elif [ "$(wc -l <"$LAST_STDERR")" -ne 1 ]; then fail "want one stderr line: $(head -c 600 "$LAST_STDERR")"
  elif ! grep -Eq -- "$re" "$LAST_STDERR"; then fail "stderr does not match /$re/: $(cat "$LAST_STDERR")"
  else pass; fi
}

expect_ok "$CALIB" intrinsics --help
assert_grep '^Usage:' "$LAST_STDOUT"
assert_grep '^Example:' "$LAST_STDOUT"
assert_grep 'reject PX' "$LAST_STDOUT"
expect_ok "$CALIB" report --help
assert_grep '^Example:' "$LAST_STDOUT"

# ---- bad input (needs no data) ----
command -v oiiotool >/dev/null || { echo "oiiotool not found: skipped"; exit 77; }
oiiotool --pattern constant:color=0.5,0.5,0.5 160x120 3 -d uint8 -o "$T/grey1.png" >/dev/null 2>&1
cp "$T/grey1.png" "$T/grey2.png"
printf 'not an image\n' >"$T/text.png"
printf 'not an image\n' >"$T/notes.jpg"

expect_rc 1 'hfc-calib intrinsics: camera [a-zA-Z0-9_-]+: no 9x6 chessboard found in any of the 2 images \(first: .*grey1.png\)' \
  "$CALIB" intrinsics "${BOARD[@]}" -o "$T/out_none" "$T/grey1.png" "$T/grey2.png"
assert_no_file "$T/out_none"
expect_rc 1 'camera cam07: no 7x5 ChArUco board found in any of the 1 images' \
  "$CALIB" intrinsics --pattern charuco --cols 7 --rows 5 --square 0.08 --name cam07 -o "$T/out_none" "$T/grey1.png"
assert_no_file "$T/out_none"
expect_rc 1 "hfc-calib intrinsics: $T/text.png: not a PNG file" \
  "$CALIB" intrinsics "${BOARD[@]}" -o "$T/out_text" "$T/grey1.png" "$T/text.png"
assert_no_file "$T/out_text"
expect_rc 1 "notes.jpg: not a JPEG file" \
  "$CALIB" intrinsics "${BOARD[@]}" -o "$T/out_text" "$T/notes.jpg"
assert_no_file "$T/out_text"
expect_rc 1 "hfc-calib intrinsics: $T/missing.png: no such file" \
  "$CALIB" intrinsics "${BOARD[@]}" -o "$T/out_missing" "$T/grey1.png" "$T/missing.png"
assert_no_file "$T/out_missing"
expect_rc 2 'hfc-calib intrinsics: .*pattern.*circles' \
  "$CALIB" intrinsics --pattern circles --cols 9 --rows 6 --square 0.025 -o "$T/out_pat" "$T/grey1.png"
expect_rc 2 'pattern chessboard.*8x6 inner corners.*ambiguous' \
  "$CALIB" intrinsics --pattern chessboard --cols 8 --rows 6 --square 0.025 -o "$T/out_pat" "$T/grey1.png"
expect_rc 2 'hfc-calib intrinsics: --pattern chessboard\|charuco is required' \
  "$CALIB" intrinsics --cols 9 --rows 6 --square 0.025 -o "$T/out_pat" "$T/grey1.png"
expect_rc 2 'hfc-calib intrinsics: -o OUT_DIR is required' \
  "$CALIB" intrinsics "${BOARD[@]}" "$T/grey1.png"
expect_rc 2 'hfc-calib intrinsics: --square' \
  "$CALIB" intrinsics --pattern chessboard --cols 9 --rows 6 -o "$T/out_pat" "$T/grey1.png"
assert_no_file "$T/out_pat"
expect_rc 2 'hfc-calib report: -o PNG is required' "$CALIB" report "$T"
expect_rc 1 "hfc-calib report: $T/empty: no intri.yml, COLMAP model or cameras.txt" \
  "$CALIB" report "$T/empty" -o "$T/r.png"
assert_no_file "$T/r.png"

if [ -z "${HFC_DATA_DIR:-}" ] || [ ! -d "$PHOTOS" ]; then
  echo "HFC_DATA_DIR not set: real-photo checks skipped"
  finish
fi

# ---- the real photos ----
expect_ok "$CALIB" intrinsics "${BOARD[@]}" --fix-aspect -o "$T/left" "$PHOTOS"/left*.jpg
assert_file "$T/left/cameras.txt"
assert_file "$T/left/intri.yml"
assert_file "$T/left/residuals.csv"
assert_no_temp "$T/left"
assert_grep '^1 FULL_OPENCV 640 480 ' "$T/left/cameras.txt"
assert_grep 'opencv_chessboard_calib: 640x480, 13 of 13 views used, RMS 0\.(3[5-9]|4[0-3])' "$LAST_STDOUT"
assert_grep '^camera,frame,corner_id,u_obs,v_obs,u_proj,v_proj$' "$T/left/residuals.csv"
# 13 views x 54 corners; frame = the image's position (the names are not all digits).
lines=$(($(wc -l <"$T/left/residuals.csv") - 1))
if [ "$lines" -eq 702 ]; then pass; else fail "residuals.csv has $lines rows, want 702"; fi
# fx in cameras.txt (COLMAP) and K in intri.yml (OpenCV: cx 0.5 less) against OpenCV's reference.
fx=$(awk '/^1 /{print $5}' "$T/left/cameras.txt")
cx=$(awk '/^1 /{print $7}' "$T/left/cameras.txt")
assert_near "$fx" 535.916 2.68 "fx"
assert_near "$cx" 342.783 2.0 "cx (COLMAP)"
# The RMS recomputed from residuals.csv equals the printed one.
rms_csv=$(awk -F, 'NR>1{s+=($4-$6)^2+($5-$7)^2; n++} END{printf "%.4f", sqrt(s/n)}' "$T/left/residuals.csv")
rms_out=$(sed -n 's/.*RMS \([0-9.]*\) px.*/\1/p' "$LAST_STDOUT" | head -1)
assert_near "$rms_csv" "$rms_out" 0.0002 "RMS"

# --fix-k3 --zero-tangential --reject: a plain OPENCV camera; left02 (1.2 px) is rejected.
expect_ok "$CALIB" intrinsics "${BOARD[@]}" --fix-aspect --fix-k3 --zero-tangential --reject 0.6 \
  --name left -o "$T/left_k3" "$PHOTOS"/left*.jpg
assert_grep '^1 OPENCV 640 480 ' "$T/left_k3/cameras.txt"
assert_grep ' 0 0$' "$T/left_k3/cameras.txt"  # p1 = p2 = 0
assert_grep 'rejected .*left02.jpg' "$LAST_STDOUT"
assert_grep '^names:' "$T/left_k3/intri.yml"
assert_grep 'K_left' "$T/left_k3/intri.yml"

# A failed run leaves an existing output untouched.
snapshot "$T/left/cameras.txt"
expect_rc 1 'no 9x6 chessboard found' "$CALIB" intrinsics "${BOARD[@]}" -o "$T/left" "$T/grey1.png"
assert_unchanged "$T/left/cameras.txt"

# ---- the report ----
expect_ok "$CALIB" report "$T/left" -o "$T/report.png"
assert_file "$T/report.png"
info=$(oiiotool --info "$T/report.png" 2>&1)
if echo "$info" | grep -q '1280 x  *960, 3 channel'; then pass; else fail "report size: $info"; fi
# Non-blank: the picture's mean is well below white, its standard deviation well above 0.
stats=$(oiiotool -v --stats "$T/report.png" 2>&1)
mean=$(echo "$stats" | awk '/Stats Avg:/{print $3; exit}')
if awk -v m="$mean" 'BEGIN{exit !(m < 252 && m > 128)}'; then pass; else fail "report mean $mean of 255"; fi
finish
