#!/usr/bin/env bash
# hfc-rig on the shared 8-camera synthetic studio: the body skeleton fitted to keypoints
# triangulated in the scan frames (hfc_triangulate), on the scan's GT mesh.
. "$(dirname "$0")/lib.sh"
S=${HFC_STUDIO8:?the studio8 fixture sets HFC_STUDIO8}
RIG=$(tool hfc-rig)
expect_ok "$RIG" "$S/scan/gt/meshes/000000.ply" --keypoints "$S/scan" --keypoints-subdir gt/keypoints \
  --skeleton body --save-skeleton "$T/fitted.json" -o "$T/actor.glb"
grep -Eq "hfc-rig: 4[0-9] joints from the triangulated keypoints" "$LAST_STDERR" && pass || fail "joints from keypoints: $(cat "$LAST_STDERR")"
expect_ok "$(tool hfc-charconv)" "$T/actor.glb" --info
grep -q "^joints: 48" "$LAST_STDOUT" && pass || fail "48 joints"
grep -q "^landmarks: 27" "$LAST_STDOUT" && pass || fail "27 landmarks"
# The fitted knees sit between hips and ankles, about 0.4-0.5 m apart in height from the hips.
python3 - "$T/fitted.json" <<'PY' && pass || fail "fitted skeleton proportions"
import json, sys
j = {x["name"]: x["head"] for x in json.load(open(sys.argv[1]))["joints"]}
ok = all(j[f"{s}_hip"][1] > j[f"{s}_knee"][1] > j[f"{s}_ankle"][1] for s in "lr")
ok = ok and 0.3 < j["l_hip"][1] - j["l_knee"][1] < 0.6
sys.exit(0 if ok else 1)
PY
expect_fail "hfc-rig: give --joints or --keypoints, not both" "$RIG" "$S/scan/gt/meshes/000000.ply" \
  --keypoints "$S/scan" --joints "$T/fitted.json" -o "$T/x.glb"
finish
