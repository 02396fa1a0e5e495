#!/usr/bin/env bash
# hfc-kpconv: normalise OpenPose JSON files; values checked with jq, hostile inputs rejected.
. "$(dirname "$0")/lib.sh"
KP=$(tool hfc-kpconv)
command -v jq >/dev/null || { echo "jq not installed"; exit 77; }

check_tool_contract hfc-kpconv

# triplets N X0 Y0 C: N keypoints (x = X0 + k, y = Y0 + k / 4, confidence C) as "a,b,c,...".
triplets() {
  awk -v n="$1" -v x="$2" -v y="$3" -v c="$4" 'BEGIN {
    for (k = 0; k < n; k++) printf "%s%.10g,%.10g,%s", (k ? "," : ""), x + k, y + k / 4, c }'
}

IN="$T/in"
mkdir -p "$IN"
# Frame 1: two people as OpenPose writes them; person 0 weak (0.2), person 1 strong (0.9) with
# a face and one keypoint (RWrist) at 0.05.
P0=$(triplets 25 100 200 0.2)
P1=$(triplets 4 500 600 0.9),504,601,0.05,$(triplets 20 505 601.25 0.9)
FACE=$(triplets 70 10 20 0.5)
printf '{"version":1.3,"people":[{"person_id":[-1],"pose_keypoints_2d":[%s],"face_keypoints_2d":[],"hand_left_keypoints_2d":[],"hand_right_keypoints_2d":[],"pose_keypoints_3d":[],"face_keypoints_3d":[],"hand_left_keypoints_3d":[],"hand_right_keypoints_3d":[]},{"person_id":[-1],"pose_keypoints_2d":[%s],"face_keypoints_2d":[%s],"hand_left_keypoints_2d":[],"hand_right_keypoints_2d":[],"pose_keypoints_3d":[],"face_keypoints_3d":[],"hand_left_keypoints_3d":[],"hand_right_keypoints_3d":[]}]}' \
  "$P0" "$P1" "$FACE" >"$IN/000000_keypoints.json"
# Frame 2: pretty-printed, one COCO person with a right hand, values with many digits.
cat >"$IN/000001_keypoints.json" <<EOF
{
  "version": 1.3,
  "people": [
    { "person_id": [3],
      "pose_keypoints_2d": [$(triplets 18 0.123456789 1e-3 0.333333343)],
      "hand_right_keypoints_2d": [$(triplets 21 7 8 1)] }
  ]
}
EOF

# A plain run keeps every value (compared as numbers by jq) and writes OpenPose's layout.
OUT="$T/plain"
expect_ok "$KP" "$IN"/000000_keypoints.json "$IN"/000001_keypoints.json -O "$OUT"
assert_file "$OUT/000000_keypoints.json"
assert_file "$OUT/000001_keypoints.json"
assert_no_temp "$OUT"
# Frame 0's values are all floats already: identical numbers. Frame 1's decimals round to the
# nearest float: within float precision (relative 6e-8, checked at 1e-7).
KEYS='[.people[] | (.pose_keypoints_2d // []), (.face_keypoints_2d // []), (.hand_left_keypoints_2d // []), (.hand_right_keypoints_2d // [])] | flatten'
if [ "$(jq -c "$KEYS" "$IN/000000_keypoints.json")" = "$(jq -c "$KEYS" "$OUT/000000_keypoints.json")" ]; then
  pass
else
  fail "000000: keypoints changed by a plain rewrite"
fi
assert_near "$(jq -c "$KEYS | length" "$OUT/000000_keypoints.json")" $((75 + 75 + 210)) 0
MAXREL=$(jq -s "[(.[0] | $KEYS), (.[1] | $KEYS)] | transpose
  | map((.[0] - .[1]) / ([1, .[0], -.[0]] | max) | if . < 0 then -. else . end) | max" \
  "$IN/000001_keypoints.json" "$OUT/000001_keypoints.json")
if [ -n "$MAXREL" ]; then assert_near "$MAXREL" 0 1e-7 "(max relative change of frame 1)"; else fail "jq comparison failed"; fi
assert_near "$(jq -c "$KEYS | length" "$OUT/000001_keypoints.json")" $((54 + 63)) 0
assert_near "$(jq '.version' "$OUT/000001_keypoints.json")" 1.3 0
assert_near "$(jq '.people[0].person_id[0]' "$OUT/000001_keypoints.json")" 3 0
assert_near "$(jq '.people[0].pose_keypoints_2d | length' "$OUT/000001_keypoints.json")" 54 0
assert_near "$(jq '.people[0].pose_keypoints_2d[51]' "$OUT/000001_keypoints.json")" 17.123456789 1e-5
assert_near "$(jq '.people[0].face_keypoints_2d | length' "$OUT/000001_keypoints.json")" 0 0
assert_near "$(jq '.people[0].pose_keypoints_3d | length' "$OUT/000001_keypoints.json")" 0 0
# Single-line output, as OpenPose writes it; the same bytes when rewritten again.
assert_near "$(wc -l <"$OUT/000001_keypoints.json")" 1 0
expect_ok "$KP" "$OUT/000001_keypoints.json" -O "$T/again"
if cmp -s "$OUT/000001_keypoints.json" "$T/again/000001_keypoints.json"; then pass; else fail "rewrite not a fixed point"; fi

# --min-confidence 0.1 zeroes the 0.05 wrist; --people 1 keeps the strong person.
OUT="$T/clean"
expect_ok "$KP" --min-confidence 0.1 --people 1 "$IN/000000_keypoints.json" -O "$OUT"
O="$OUT/000000_keypoints.json"
assert_near "$(jq '.people | length' "$O")" 1 0
assert_near "$(jq '.people[0].pose_keypoints_2d[0]' "$O")" 500 0
assert_near "$(jq '.people[0].pose_keypoints_2d[1]' "$O")" 600 0
assert_near "$(jq '.people[0].pose_keypoints_2d[2]' "$O")" 0.9 1e-7
assert_near "$(jq '.people[0].pose_keypoints_2d[12]' "$O")" 0 0   # RWrist x
assert_near "$(jq '.people[0].pose_keypoints_2d[14]' "$O")" 0 0   # RWrist confidence
assert_near "$(jq '.people[0].pose_keypoints_2d[15]' "$O")" 505 0
assert_near "$(jq '.people[0].face_keypoints_2d | length' "$O")" 210 0
assert_near "$(jq '.people[0].face_keypoints_2d[207]' "$O")" 79 0
assert_near "$(jq '.people[0].face_keypoints_2d[208]' "$O")" 37.25 0
# --min-confidence 0.3 zeroes all of person 0 (25 points x 0.2) but keeps both people.
expect_ok "$KP" --min-confidence 0.3 "$IN/000000_keypoints.json" -O "$T/zero"
assert_near "$(jq '[.people[0].pose_keypoints_2d[]] | add' "$T/zero/000000_keypoints.json")" 0 0
assert_near "$(jq '.people | length' "$T/zero/000000_keypoints.json")" 2 0

# Hostile inputs: one stderr line naming the file and the problem, no output.
BAD="$T/bad"
mkdir -p "$BAD"
printf 'this is not json' >"$BAD/malformed.json"
head -c 300 "$IN/000000_keypoints.json" >"$BAD/truncated.json"
printf '{"people":[{"pose_keypoints_2d":[%s]}]}' "$(triplets 25 1 1 0.5 | sed 's/,0.5$//')" >"$BAD/short.json"
printf '{"people":[{"pose_keypoints_2d":[%s]}]}' "$(triplets 25 1 1 1.5)" >"$BAD/conf.json"
printf '{"people":[{"pose_keypoints_2d":[1e999%s]}]}' "$(triplets 25 1 1 0.5 | sed 's/^1//')" >"$BAD/inf.json"
OUT="$T/out-bad"
expect_fail '^hfc-kpconv: .*/malformed\.json: not valid JSON \(syntax error at line 1, column 1\)$' \
  "$KP" "$BAD/malformed.json" -O "$OUT"
expect_fail '^hfc-kpconv: .*/truncated\.json: truncated JSON' "$KP" "$BAD/truncated.json" -O "$OUT"
expect_fail '^hfc-kpconv: .*/short\.json: people\[0\]\.pose_keypoints_2d has 74 values, expected 75 \(BODY_25: 25 x 3\) or 54 \(COCO: 18 x 3\)$' \
  "$KP" "$BAD/short.json" -O "$OUT"
expect_fail 'conf\.json: people\[0\]\.pose_keypoints_2d\[2\]: confidence 1\.5 is above 1 \(keypoint 0, Nose\)$' \
  "$KP" "$BAD/conf.json" -O "$OUT"
expect_fail 'inf\.json: people\[0\]\.pose_keypoints_2d\[0\]: not a finite number$' "$KP" "$BAD/inf.json" -O "$OUT"
expect_fail '^hfc-kpconv: .*/nope\.json: no such file$' "$KP" "$BAD/nope.json" -O "$OUT"
"$KP" "$BAD/nope.json" -O "$OUT" 2>/dev/null
rc=$?
if [ $rc -eq 1 ]; then pass; else fail "run failure exit $rc, want 1"; fi
# A bad frame in a batch: nothing is written, not even the good frames before it.
expect_fail 'short\.json: people\[0\]' "$KP" "$IN/000000_keypoints.json" "$BAD/short.json" -O "$OUT"
assert_no_file "$OUT"

# Usage errors exit 2.
expect_fail '^hfc-kpconv: missing -O OUTDIR' "$KP" "$IN/000000_keypoints.json"
expect_fail '^hfc-kpconv: --min-confidence: 2 is not in \[0, 1\]$' "$KP" --min-confidence 2 "$IN/000000_keypoints.json" -O "$OUT"
expect_fail '^hfc-kpconv: two inputs are named 000000_keypoints\.json' \
  "$KP" "$IN/000000_keypoints.json" "$T/plain/000000_keypoints.json" -O "$OUT"
"$KP" "$IN/000000_keypoints.json" "$T/plain/000000_keypoints.json" -O "$OUT" 2>/dev/null
rc=$?
if [ $rc -eq 2 ]; then pass; else fail "usage error exit $rc, want 2"; fi

# An existing output survives a failed run; no temp file is left.
KEEP="$T/keep"
mkdir -p "$KEEP"
cp "$BAD/short.json" "$T/short_keypoints.json"
echo '{"people":[]}' >"$KEEP/short_keypoints.json"
snapshot "$KEEP/short_keypoints.json"
expect_fail 'short_keypoints\.json: people\[0\]\.pose_keypoints_2d has 74 values' "$KP" "$T/short_keypoints.json" -O "$KEEP"
assert_unchanged "$KEEP/short_keypoints.json"
assert_no_temp "$KEEP"

# An unwritable output folder (checked as nobody, since root ignores the mode).
RO="$T/readonly"
mkdir -p "$RO"
chmod 555 "$RO"
chmod 644 "$IN"/*.json
expect_fail '^hfc-kpconv: .*/readonly/000000_keypoints\.json: cannot create output: Permission denied$' \
  run_as_nobody "$KP" "$IN/000000_keypoints.json" -O "$RO"
assert_no_file "$RO/000000_keypoints.json"
assert_no_temp "$RO"
chmod 755 "$RO"

finish
