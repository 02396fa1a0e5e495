#!/usr/bin/env bash
# Benchmark of hfc-rig (issue 6, criteria 1 and 4):
#   - automatic weights vs artist weights, DQS beside LBS: the MakeHuman body (13,380 vertices,
#     cmu_mb rig, its own joint positions) against MakeHuman's weights (default_weights.mhw
#     summed per cmu_mb bone), 200 frames spread over every shared BVH clip; CesiumMan against
#     its glTF weights over 200 seeded random poses (no retargeting table knows its joint
#     names; every DOF uniform in +-0.35 rad), distances scaled as if CesiumMan were 1.75 m tall;
#   - rig times (wall clock, --threads 2, all steps: read, checks, fit, weights, graph,
#     rigidity, landmarks, write) of a synthetic 5,002-vertex template (a closed 1.75 m
#     cylinder rigged with the body skeleton fitted from a 2-joint file) and of the MakeHuman
#     body (base.obj).
#   bench/rig.sh            environment: HFC_DATA_DIR (required), HFC_BUILD_DIR
# The last line is: makehuman_dqs_mean_cm=X makehuman_dqs_p95_cm=Y cesium_dqs_mean_cm=Z rig_seconds_13k=S
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
D=${HFC_DATA_DIR:?set HFC_DATA_DIR to the shared data folder}
BIN=$("$ROOT/scripts/build.sh" | tail -1)
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
now() { date +%s.%N; }
since() { echo "$(now) - $1" | bc -l | xargs printf '%.2f'; }
kv() { tr ' ' '\n' <"$1" | sed -n "s/^$2=//p"; }
cm() { echo "100 * $1" | bc -l | xargs printf '%.3f'; }

CLIPS=()
while read -r c; do CLIPS+=("$D/$c"); done < <(sed -n 's/^ *"\(.*\.bvh\)",$/\1/p' "$ROOT/tests/unit/hfc_test_clips.h")

# MakeHuman body
"$BIN/hfc-charconv" "$D/makehuman" --rig cmu_mb --no-expressions -o "$W/artist.glb" --quiet
t=$(now)
"$BIN/hfc-rig" "$D/makehuman/mesh/base.obj" --scale 0.1 --skeleton cmu_mb \
  --makehuman "$D/makehuman" --threads 2 --quiet -o "$W/mh.glb"
T13=$(since "$t")
"$BIN/hfc-skindiff" "$W/artist.glb" "$W/mh.glb" --frames 200 "${CLIPS[@]}" >"$W/mh.txt"
echo "makehuman cmu_mb (13,380 vertices), 200 frames of ${#CLIPS[@]} clips, automatic vs artist weights:"
echo "  DQS: mean $(cm "$(kv "$W/mh.txt" dqs_mean)") cm  p95 $(cm "$(kv "$W/mh.txt" dqs_p95)") cm  max $(cm "$(kv "$W/mh.txt" dqs_max)") cm"
echo "  LBS: mean $(cm "$(kv "$W/mh.txt" lbs_mean)") cm  p95 $(cm "$(kv "$W/mh.txt" lbs_p95)") cm  max $(cm "$(kv "$W/mh.txt" lbs_max)") cm"

# CesiumMan
"$BIN/hfc-rig" "$D/khronos_gltf_rigged/CesiumMan.glb" --threads 2 --quiet -o "$W/cesium.glb"
"$BIN/hfc-skindiff" "$D/khronos_gltf_rigged/CesiumMan.glb" "$W/cesium.glb" --frames 200 \
  --height 1.75 >"$W/ces.txt"
echo "CesiumMan (3,273 vertices, scaled to 1.75 m: x$(kv "$W/ces.txt" scale)), 200 random poses (+-0.35 rad per DOF):"
echo "  DQS: mean $(cm "$(kv "$W/ces.txt" dqs_mean)") cm  p95 $(cm "$(kv "$W/ces.txt" dqs_p95)") cm  max $(cm "$(kv "$W/ces.txt" dqs_max)") cm"
echo "  LBS: mean $(cm "$(kv "$W/ces.txt" lbs_mean)") cm  p95 $(cm "$(kv "$W/ces.txt" lbs_p95)") cm  max $(cm "$(kv "$W/ces.txt" lbs_max)") cm"

# Synthetic 5,002-vertex template: 50 rings of 100 vertices and two cap centres.
python3 - "$W/cyl.obj" "$W/cyl_joints.json" <<'PY'
import math, sys
R, H, NR, NS = 0.25, 1.75, 50, 100
with open(sys.argv[1], "w") as f:
    for i in range(NR):
        for j in range(NS):
            a = 2 * math.pi * j / NS
            f.write(f"v {R * math.cos(a):.6f} {H * i / (NR - 1):.6f} {R * math.sin(a):.6f}\n")
    f.write(f"v 0 0 0\nv 0 {H} 0\n")
    bot, top = NR * NS + 1, NR * NS + 2
    for i in range(NR - 1):
        for j in range(NS):
            a = i * NS + j + 1; b = i * NS + (j + 1) % NS + 1
            f.write(f"f {a} {a + NS} {b + NS} {b}\n")
    for j in range(NS):
        f.write(f"f {bot} {j + 1} {(j + 1) % NS + 1}\n")
        t = (NR - 1) * NS
        f.write(f"f {top} {t + (j + 1) % NS + 1} {t + j + 1}\n")
with open(sys.argv[2], "w") as f:
    f.write('{"format": "hifecap-joints", "joints": {"pelvis": [0, 0.9, 0], "head": [0, 1.55, 0]}}\n')
PY
t=$(now)
"$BIN/hfc-rig" "$W/cyl.obj" --skeleton body --joints "$W/cyl_joints.json" --threads 2 --quiet \
  -o "$W/cyl.glb"
T5=$(since "$t")
echo "rig time, all steps, --threads 2: 5,002-vertex template ${T5} s (limit 30 s); 13,380-vertex MakeHuman body ${T13} s (limit 120 s)"
echo "makehuman_dqs_mean_cm=$(cm "$(kv "$W/mh.txt" dqs_mean)") makehuman_dqs_p95_cm=$(cm "$(kv "$W/mh.txt" dqs_p95)") cesium_dqs_mean_cm=$(cm "$(kv "$W/ces.txt" dqs_mean)") rig_seconds_13k=${T13}"
